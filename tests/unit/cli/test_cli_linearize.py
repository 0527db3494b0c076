"""``uv-casadi linearize`` through main([...]): the JSON report, the text, bad input."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import uv_casadi.analysis.trim
from uv_casadi.cli import linearize as linearize_command
from uv_casadi.errors import InputError

from .cli_run import assert_bad_input, assert_json_error, run


def test_linearize_json(capsys: pytest.CaptureFixture[str]) -> None:
    ran = run(capsys, "linearize", "--model", "full", "--speed", "1", "--json")
    assert ran.code == 0, ran.err
    data = ran.json()
    for key in ("A", "B", "states", "inputs", "eigenvalues", "controllable_rank"):
        assert key in data
    assert np.asarray(data["A"]).shape == (12, 12) and np.asarray(data["B"]).shape == (12, 4)
    assert data["controllable_rank"] == 10 and data["uncontrollable_modes"] == ["roll"]
    assert all(len(ev) == 2 for ev in data["eigenvalues"])
    code, out, err = run(capsys, "linearize", "--model", "restoring")
    assert code == 0 and "5.4249 rad/s" in out and "1.0959 rad/s" in out
    heavy = ["linearize", "--model", "restoring", "--speed", "1", "--terms", "restoring"]
    code, _, err = run(capsys, *heavy, "--sensors", "depth")
    assert code == 2 and "--sensors" in err


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["linearize", "--speed", "-1"], "--speed"),
        (["linearize", "--speed", "inf"], "--speed"),
        (["linearize", "--speed", "1e160"], "--speed"),  # trim_cruise: at most 100 m/s
        (["linearize", "--speed", "fast"], "--speed"),
        (["linearize", "--model", "sporty"], "--model"),
        (["linearize", "--terms", "drag"], "--terms"),
        (["linearize", "--model", "restoring", "--params", "/nonexistent.toml"], "--params"),
        (["linearize", "--model", "restoring", "--current", "0.1,0,0"], "--current"),
        (["linearize", "--model", "restoring", "--sensors", "depth"], "--sensors"),
    ],
)
def test_bad_input_exits_2_naming_the_flag(
    capsys: pytest.CaptureFixture[str], argv: list[str], says: str
) -> None:
    ran = run(capsys, *argv, "--json")
    assert_bad_input(ran, says)
    assert_json_error(ran, says)


@pytest.mark.parametrize(("argument", "flag"), sorted(linearize_command.FLAGS.items()))
def test_every_argument_of_the_table_names_its_flag(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argument: str,
    flag: str,
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise InputError(argument, "is not what was expected")

    monkeypatch.setattr(uv_casadi.analysis.trim, "trim_cruise", refuse)
    ran = run(capsys, "linearize", "--model", "restoring")
    assert ran.err == f"uv-casadi: error: argument {flag}: is not what was expected\n"


def test_no_cruise_exits_3(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_trim(model: object, speed: float) -> SimpleNamespace:
        return SimpleNamespace(success=False, message="no level cruise")

    monkeypatch.setattr(uv_casadi.analysis.trim, "trim_cruise", no_trim)
    ran = run(capsys, "linearize", "--model", "restoring", "--speed", "2", "--json")
    assert ran.code == 3
    assert ran.err == "uv-casadi: cannot cruise at 2 m/s: no level cruise\n"
    report = ran.json()
    assert report["status"] == "refused" and report["exit_code"] == 3


def test_an_absurd_speed_is_refused_in_words(capsys: pytest.CaptureFixture[str]) -> None:
    """1e160 m/s once overflowed the drag; trim_cruise refuses it, named as --speed."""
    ran = run(capsys, "linearize", "--speed", "1e160", "--json")
    assert_bad_input(ran, "--speed")
    assert ran.err.startswith("uv-casadi: error: argument --speed: must be at most 100 m/s")
    assert_json_error(ran, "--speed")
