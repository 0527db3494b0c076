"""The parser: every value flag takes a negative value as typed; argparse's errors exit 2."""

from __future__ import annotations

import pytest

from uv_casadi import __version__
from uv_casadi.cli.common import UsageError
from uv_casadi.cli.parser import build_command_line, join_negative_values

from .cli_run import assert_bad_input, assert_json_error, run

COMMAND_LINE = build_command_line()
REQUIRED = {
    "simulate": ["--thrust", "1,2,3,4"],
    "plan": ["--target", "1,0,0,0,0,0"],
    "sweep": ["study.toml", "--out", "results.parquet"],
    "identify": ["--data", "run.csv", "--estimate", "hydrodynamics.cd_axial"],
    "mpc": ["--target", "1,0,0,0,0,0"],
}


def _required(command: str, option: str) -> list[str]:
    if command == "simulate" and option in ("--thrust", "--thrust-file"):
        return []  # one of the two, and this is it
    if command in ("plan", "mpc") and option == "--target":
        return []
    return REQUIRED.get(command, [])


def test_every_command_has_its_value_flags() -> None:
    assert set(COMMAND_LINE.commands) == {
        "simulate", "cases", "linearize", "plan", "params", "sweep", "identify", "mpc",
    }  # fmt: skip
    assert {"--thrust", "--x0", "--dt", "--current"} <= COMMAND_LINE.commands[
        "simulate"
    ].value_options
    assert "--json" not in COMMAND_LINE.commands["simulate"].value_options
    plan = COMMAND_LINE.commands["plan"].value_options
    assert {"--target", "--start", "--obstacle", "--waypoint", "--thrust-min"} <= plan
    assert "--free-time" not in plan and "--compiled" not in plan


@pytest.mark.parametrize("command", sorted(COMMAND_LINE.commands))
def test_negative_values_as_typed(command: str) -> None:
    """``--flag -1`` and ``--flag=-1`` give every value flag -1 (never "expected one argument")."""
    for option in sorted(COMMAND_LINE.commands[command].value_options):
        dest = option.removeprefix("--").replace("-", "_")
        for typed in ("-1", "-1.5", "-.5", "-inf", "-5,0,0"):
            for argv in ([option, typed], [f"{option}={typed}"]):
                try:
                    args = COMMAND_LINE.parse([command, *_required(command, option), *argv])
                except UsageError as exc:  # only a conversion may fail: -5,0,0 is no number
                    assert "invalid" in str(exc) and option in str(exc), exc
                    integers = ("--intervals", "--substeps", "--max-iterations", "--seed")
                    assert "," in typed or option in integers, exc
                    continue
                value = getattr(args, dest)
                value = value[-1] if isinstance(value, list) else value
                assert str(value) == typed or float(value) == float(typed), (option, typed)


def test_the_typed_strings_reach_the_command() -> None:
    args = COMMAND_LINE.parse(["plan", "--target", "-5,0,0,0,0,0", "--start", "-1,-2,-3,0,0,-90",
                               "--obstacle", "-2,0,0,0.5", "--obstacle", "-3,1,0,0.5",
                               "--thrust-min", "-30", "--free-time"])  # fmt: skip
    assert args.target == "-5,0,0,0,0,0" and args.start == "-1,-2,-3,0,0,-90"
    assert args.obstacle == ["-2,0,0,0.5", "-3,1,0,0.5"] and args.thrust_min == -30.0
    assert args.free_time is True


def test_join_negative_values() -> None:
    flags = {"--target", "--dt"}
    assert join_negative_values(["--target", "-5,0", "--dt", "-1"], flags) == [
        "--target=-5,0", "--dt=-1",
    ]  # fmt: skip
    # a flag follows, not a value; a flag that takes none; after --, as typed
    assert join_negative_values(["--target", "--dt", "1"], flags) == ["--target", "--dt", "1"]
    assert join_negative_values(["--json", "-5"], flags) == ["--json", "-5"]
    assert join_negative_values(["--", "--dt", "-1"], flags) == ["--", "--dt", "-1"]
    assert join_negative_values(["--dt", "-x"], flags) == ["--dt", "-x"]


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["frobnicate"], "COMMAND"),
        (["simulate"], "--thrust"),
        (["simulate", "--thrust", "1,2,3,4", "--thrust-file", "f.csv"], "--thrust-file"),
        (["simulate", "--thrust", "1,2,3,4", "--bogus"], "--bogus"),
        (["simulate", "--thrust"], "--thrust"),
        (["simulate", "--thrust", "1,2,3,4", "--dt", "abc"], "--dt"),
        (["plan"], "--target"),
        (["plan", "--target", "1,0,0,0,0,0", "--t-final", "5", "--free-time"], "--free-time"),
        (["plan", "--target", "1,0,0,0,0,0", "--intervals", "2.5"], "--intervals"),
    ],
)
def test_argparse_errors_exit_2_naming_the_flag(
    capsys: pytest.CaptureFixture[str], argv: list[str], flag: str
) -> None:
    ran = run(capsys, *argv, "--json")
    assert_bad_input(ran, flag)
    assert_json_error(ran, flag)


def test_help_and_version_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    ran = run(capsys, "--version")
    assert ran.code == 0 and __version__ in ran.out
    ran = run(capsys, "plan", "--help")
    assert ran.code == 0 and "--target" in ran.out and "--thrust-min" in ran.out
    ran = run(capsys, "simulate", "--help")
    assert "restoring" in ran.out  # the default model is named in --help
    ran = run(capsys)
    assert ran.code == 2 and "simulate" in ran.out and "linearize" in ran.out
