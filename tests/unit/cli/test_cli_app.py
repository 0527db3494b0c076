"""main() and run() (cli/app.py): the exit codes, the error reports, one real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from uv_casadi.cli import main
from uv_casadi.cli.app import COMMANDS
from uv_casadi.cli.parser import build_command_line

from .cli_run import assert_bad_input, run

BASE = {
    "simulate": ["simulate", "--thrust", "1,2,3,4", "--t-final", "0.1"],
    "cases": ["cases", "--no-plot", "--t-final", "0.1"],
    "linearize": ["linearize"],
    "plan": ["plan", "--target", "1,0,0,0,0,0"],
}
"""Each command with what it requires: one flag more, and it must refuse."""

NUMBERS = {
    ("simulate", "--thrust"): "1,{},3,4",
    ("simulate", "--x0"): "0,0,0,0,0,0,0,0,0,0,0,{}",
    ("simulate", "--current"): "0,{},0",
    ("cases", "--current"): "0,{},0",
    ("linearize", "--current"): "0,{},0",
    ("plan", "--current"): "0,{},0",
    ("plan", "--target"): "{},0,0,0,0,0",
    ("plan", "--start"): "0,0,0,{},0,0",
    ("plan", "--depth-window"): "-1,{}",
    ("plan", "--obstacle"): "1,1,1,{}",
    ("plan", "--waypoint"): "1,{},0",
    ("plan", "--target-tol"): "{},1",
}
"""The flags of comma-separated numbers (one of them not finite), by command."""


def numeric_flags() -> list[tuple[str, str, str]]:
    """Every flag of a number (``type=float`` or ``int``), and of comma-separated numbers."""
    found = []
    for name, cmd in build_command_line().commands.items():
        for action in cmd.parser._actions:
            if action.type in (float, int) and name in BASE:
                found.append((name, action.option_strings[0], "{}"))
    found += [(name, flag, text) for (name, flag), text in NUMBERS.items()]
    return found


@pytest.mark.parametrize(("command", "flag", "text"), numeric_flags())
@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_every_number_must_be_finite(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    command: str,
    flag: str,
    text: str,
    value: str,
) -> None:
    """--time-weight inf once reached IPOPT; no number of any command may be infinite or NaN."""
    argv = [*BASE[command], flag, text.format(value)]
    if command == "cases":
        argv += ["--out-dir", str(tmp_path / "out")]
    if flag == "--time-weight":
        argv.append("--free-time")
    if flag == "--current":
        argv += ["--model", "full"]
    ran = run(capsys, *argv)
    assert_bad_input(ran, flag)
    assert not (tmp_path / "out").exists()


def test_the_entry_points_are_the_functions() -> None:
    """``uv_casadi.cli:run`` (the console script) and ``main``; no module shadows them."""
    import uv_casadi.cli
    from uv_casadi.cli import app

    assert uv_casadi.cli.main is app.main and callable(uv_casadi.cli.main)
    assert uv_casadi.cli.run is app.run


def test_python_dash_m() -> None:
    ran = subprocess.run([sys.executable, "-m", "uv_casadi", "--version"],
                         capture_output=True, text=True)  # fmt: skip
    assert ran.returncode == 0 and ran.stdout.startswith("uv-casadi "), ran.stderr


def test_every_subcommand_has_its_module() -> None:
    assert list(COMMANDS) == list(build_command_line().commands)


def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "frobnicate")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "frobnicate" in err and "Traceback" not in err


def test_main_reads_sys_argv(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sys, "argv", ["uv-casadi", "simulate", "--thrust", "1,2,3"])
    assert main() == 2
    assert "--thrust" in capsys.readouterr().err


def test_an_interrupt_exits_130(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import uv_casadi.model.paramfile

    def interrupted(*args: object) -> str:
        raise KeyboardInterrupt

    monkeypatch.setattr(uv_casadi.model.paramfile, "params_to_toml", interrupted)
    code, _, err = run(capsys, "params")
    assert code == 130 and err == "uv-casadi: interrupted\n"


def test_real_subprocess(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("uv-casadi")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "uv_casadi"]
    ok = subprocess.run([*cmd, "simulate", "--thrust", "14,21,33,22", "--json"],
                        capture_output=True, text=True, cwd=tmp_path)  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["steps"] == 2000
    bad = subprocess.run([*cmd, "simulate", "--thrust", "1,2,3", "--json"],
                         capture_output=True, text=True)  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
    assert json.loads(bad.stdout)["argument"] == "--thrust"
