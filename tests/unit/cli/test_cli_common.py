"""The shared pieces: the library's InputError named by a flag, value parsing, the reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uv_casadi.cli.common import (
    NumericalFailureError,
    RequestNotMetError,
    UsageError,
    argparse_usage_error,
    check_out_dir,
    check_outputs,
    floats,
    state_from_degrees,
    thrust_label,
    usage_error,
)
from uv_casadi.errors import InputError

FLAGS = {"dt": "--dt", "x0": "--x0"}


def test_an_argument_of_the_table_is_named_by_its_flag() -> None:
    err = usage_error(InputError("dt", "must be a positive finite number (s), got -1.0"), FLAGS)
    assert err.message == "argument --dt: must be a positive finite number (s), got -1.0"
    assert err.argument == "--dt" and err.exit_code == 2


def test_the_source_of_the_value_is_kept() -> None:
    exc = InputError("dt", "must divide the file's intervals", source="thrust file f.csv")
    assert usage_error(exc, FLAGS).message == (
        "argument --dt: thrust file f.csv: must divide the file's intervals"
    )


def test_values_typed_in_degrees_are_said_to_be_in_radians() -> None:
    """The library quotes the converted value: the message says its angles are radians."""
    exc = InputError("x0", "must be 12 finite numbers (m, rad, m/s, rad/s), got [0.0, 1.5708]")
    err = usage_error(exc, FLAGS, in_radians={"x0"})
    assert err.message == f"argument --x0: {exc.detail} (angles in radians)"
    assert usage_error(exc, FLAGS).message == f"argument --x0: {exc.detail}"
    other = usage_error(InputError("dt", "must be positive"), FLAGS, in_radians={"x0"})
    assert other.message == "argument --dt: must be positive"


def test_a_message_is_not_taken_for_a_flag() -> None:
    """The library names Python arguments only; an unknown one is not a flag of ours."""
    err = usage_error(InputError("--thrust-file", "is not a Python argument"), FLAGS)
    assert err.argument is None and err.message == "--thrust-file is not a Python argument"


def test_arguments_the_table_does_not_name() -> None:
    exc = InputError("[rigid_body].mass", "must be positive, got -3", source="params file p.toml")
    err = usage_error(exc, {"path": "--params"}, fallback="--params")
    assert err.argument == "--params"
    assert err.message == f"argument --params: {exc}"
    err = usage_error(InputError("method", "must be rk4"), FLAGS)
    assert err.argument is None and err.message == "method must be rk4"


def test_reports() -> None:
    err = UsageError.for_flag("--dt", "must be positive")
    assert err.line() == "uv-casadi: error: argument --dt: must be positive"
    assert err.report() == {
        "status": "error",
        "argument": "--dt",
        "message": "argument --dt: must be positive",
        "exit_code": 2,
    }
    fail = NumericalFailureError("non-finite at t = 1 s", time=1.0)
    assert fail.line() == "uv-casadi: numerical failure: non-finite at t = 1 s"
    assert fail.report() == {"status": "numerical_failure", "time": 1.0, "argument": None,
                             "message": "non-finite at t = 1 s", "exit_code": 1}  # fmt: skip
    unmet = RequestNotMetError("too far", heading="cannot plan this", status="refused")
    assert unmet.line() == "uv-casadi: cannot plan this: too far" and unmet.exit_code == 3
    assert unmet.report()["status"] == "refused"


@pytest.mark.parametrize(
    ("message", "flag"),
    [
        ("argument --dt: invalid float value: 'abc'", "--dt"),
        ("argument --thrust/-t: expected one argument", "--thrust"),
        ("the following arguments are required: --target, --start", "--target"),
        ("one of the arguments --thrust --thrust-file is required", "--thrust"),
        ("unrecognized arguments: --bogus 3", "--bogus"),
        ("something else", None),
    ],
)
def test_argparse_errors_name_their_flag(message: str, flag: str | None) -> None:
    err = argparse_usage_error(message)
    assert err.argument == flag and err.message == message


def test_floats() -> None:
    assert floats("--x", "-5, 0,1e-3") == [-5.0, 0.0, 1e-3]
    assert floats("--x", "1,2", (2, 3)) == [1.0, 2.0]
    with pytest.raises(
        UsageError, match=r"^argument --x: expected 3 comma-separated numbers \(m\), got 2$"
    ):
        floats("--x", "1,2", 3, " (m)")
    with pytest.raises(UsageError, match="expected 6 or 12"):
        floats("--x", "1,2", (6, 12))
    with pytest.raises(UsageError, match="'a' is not a number"):
        floats("--x", "1,a")
    with pytest.raises(UsageError, match="finite"):
        floats("--x", "1,nan")
    with pytest.raises(UsageError, match="'' is not a number"):
        floats("--x", "1,,2")


def test_state_from_degrees() -> None:
    pose = state_from_degrees("--target", "1,2,3,90,-45,180", (6,))
    np.testing.assert_allclose(pose, [1, 2, 3, np.pi / 2, -np.pi / 4, np.pi], rtol=1e-15, atol=0)
    state = state_from_degrees("--x0", "0,0,0,0,0,0,1,2,3,180,90,-90")
    np.testing.assert_allclose(
        state[6:], [1, 2, 3, np.pi, np.pi / 2, -np.pi / 2], rtol=1e-15, atol=0
    )
    with pytest.raises(UsageError, match="--x0"):
        state_from_degrees("--x0", "0,0,0,0,0,0")


def test_check_outputs(tmp_path: Path) -> None:
    """Each file and its sidecar checked; the real paths, in order; the later flag named."""
    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    assert check_outputs([("--out", None), ("--plot", None)]) == []
    assert check_outputs([("--out", str(a)), ("--plot", str(b))]) == [
        a, tmp_path / "a.csv.json", b, tmp_path / "b.png.json",
    ]  # fmt: skip
    with pytest.raises(UsageError, match=r"^argument --out: .*/no/a\.csv: cannot be written"):
        check_outputs([("--out", str(tmp_path / "no" / "a.csv"))])
    with pytest.raises(UsageError, match=r"^argument --plot: .*: is a folder"):
        check_outputs([("--plot", str(tmp_path))])
    (tmp_path / "k.csv.json").mkdir()
    with pytest.raises(UsageError, match=r"^argument --out: sidecar .*k\.csv\.json: is a folder"):
        check_outputs([("--out", str(tmp_path / "k.csv"))])
    with pytest.raises(UsageError, match=r"^argument --plot: .*got '\.jpg'$"):
        check_outputs([("--plot", str(tmp_path / "f.jpg"))])
    with pytest.raises(UsageError, match=r"^argument --plot: .*got none$"):
        check_outputs([("--plot", str(tmp_path / "f"))])
    assert check_outputs([("--plot", str(tmp_path / "f.SVG"))])[0].name == "f.SVG"
    assert check_outputs([("--out", str(tmp_path / "f.jpg"))], figures=())  # not a figure
    with pytest.raises(UsageError, match=r"^argument --plot: .* as --plot's file and as --out's"):
        check_outputs([("--out", str(a)), ("--plot", str(a))])


def test_check_out_dir(tmp_path: Path) -> None:
    assert check_out_dir("--out-dir", str(tmp_path), ["a.csv"]) == tmp_path
    assert check_out_dir("--out-dir", str(tmp_path / "new" / "deeper"), ["a.csv"]) == (
        tmp_path / "new" / "deeper"
    )
    (tmp_path / "a.csv.json").mkdir()
    with pytest.raises(UsageError, match=r"^argument --out-dir: sidecar .*a\.csv\.json: is a"):
        check_out_dir("--out-dir", str(tmp_path), ["a.csv"])
    (tmp_path / "f").write_text("")
    with pytest.raises(UsageError, match=r"^argument --out-dir: .*f: exists and is not a folder"):
        check_out_dir("--out-dir", str(tmp_path / "f"), [])
    with pytest.raises(UsageError, match=r"cannot be made, .*f is not a folder$"):
        check_out_dir("--out-dir", str(tmp_path / "f" / "sub"), [])
    for pseudo in ("/proc/xx", "/sys/xx", "/dev/xx", "/proc"):
        with pytest.raises(UsageError, match=r"^argument --out-dir: .*: is under /"):
            check_out_dir("--out-dir", pseudo, [])


def test_thrust_label() -> None:
    assert thrust_label((14.0, 21.0, 33.5, -22.0)) == "[14, 21, 33.5, -22] N"
