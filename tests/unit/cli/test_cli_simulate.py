"""``uv-casadi simulate`` through main([...]): bad input, files, thrust files, failures."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import uv_casadi.simulation.runner
from uv_casadi import Trajectory, build_model, simulate
from uv_casadi.cli import simulate as simulate_command
from uv_casadi.errors import InputError

from .cli_run import HEADER, assert_bad_input, assert_json_error, run

STATE_ATOL = 1e-12  # the same RK4 run, through the CLI or from Python
RE_SIMULATED_ATOL = 1e-12  # x0 through the CSV's Euler angles and back to a quaternion
HALF_STEP_ATOL = 1e-6  # two RK4 step sizes differ by their O(dt^4) errors
THRUST = ("simulate", "--thrust", "1,2,3,4")


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["simulate", "--thrust", "14,21,33"], "--thrust"),
        (["simulate", "--thrust", "1,2,3,4,5"], "--thrust"),
        (["simulate", "--thrust", "1,2,nan,4"], "--thrust"),
        (["simulate", "--thrust", "1,2,x,4"], "--thrust"),
        ([*THRUST, "--dt", "0"], "--dt"),
        ([*THRUST, "--dt", "abc"], "--dt"),
        ([*THRUST, "--t-final", "-1"], "--t-final"),
        ([*THRUST, "--t-final", "0.015"], "--t-final"),
        ([*THRUST, "--model", "sporty"], "--model"),
        ([*THRUST, "--terms", "restoring,drag"], "--terms"),
        ([*THRUST, "--terms", ","], "--terms"),
        ([*THRUST, "--kinematics", "rodrigues"], "--kinematics"),
        ([*THRUST, "--x0", "0,0,0"], "--x0"),
        ([*THRUST, "--x0", "0,0,0,0,0,0,0,0,0,0,0,inf"], "--x0"),
        ([*THRUST, "--out", "/nonexistent/dir/o.csv"], "--out"),
        ([*THRUST, "--plot", "/nonexistent/dir/o.png"], "--plot"),
        ([*THRUST, "--out", "/"], "--out"),
        (["simulate"], "--thrust"),
        ([*THRUST, "--bogus"], "--bogus"),
        ([*THRUST, "--current", "1,2"], "--current"),
        ([*THRUST, "--current", "0.1,0,0"], "--current"),
        ([*THRUST, "--params", "/nonexistent.toml"], "--params"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], names: str
) -> None:
    assert_bad_input(run(capsys, *argv), names)


@pytest.mark.parametrize(
    ("argv", "flag", "detail"),
    [
        (["--dt", "-1"], "--dt", "must be a positive finite number (s), got -1.0"),
        (["--t-final", "0.015"], "--t-final", "whole number of steps"),
        (["--model", "sporty"], "--model", "'sporty'"),
        (["--kinematics", "rodrigues"], "--kinematics", "'rodrigues'"),
    ],
)
def test_the_library_checks_and_the_flag_is_named(
    capsys: pytest.CaptureFixture[str], argv: list[str], flag: str, detail: str
) -> None:
    """The library's InputError names its Python argument; the CLI names the flag."""
    ran = run(capsys, *THRUST, *argv, "--json")
    assert ran.err.startswith(f"uv-casadi: error: argument {flag}: ") and detail in ran.err
    assert_json_error(ran, flag)


@pytest.mark.parametrize(("argument", "flag"), sorted(simulate_command.FLAGS.items()))
def test_every_argument_of_the_table_names_its_flag(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argument: str,
    flag: str,
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise InputError(argument, "is not what was expected")

    monkeypatch.setattr(uv_casadi.simulation.runner, "simulate", refuse)
    ran = run(capsys, *THRUST)
    note = " (angles in radians)" if argument in simulate_command.IN_RADIANS else ""
    assert ran.err == f"uv-casadi: error: argument {flag}: is not what was expected{note}\n"


def test_the_thrust_of_a_thrust_file_is_named_by_the_file(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise InputError("thrust", "has too many rows")

    monkeypatch.setattr(uv_casadi.simulation.runner, "simulate", refuse)
    path = write_file(tmp_path / "f.csv", "t,f1,f2,f3,f4\n0,1,1,1,1\n1,1,1,1,1\n")
    ran = run(capsys, "simulate", "--thrust-file", str(path))
    assert ran.err == "uv-casadi: error: argument --thrust-file: has too many rows\n"


def test_an_argument_without_a_flag_keeps_the_library_message(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise InputError("method", "must be rk4")

    monkeypatch.setattr(uv_casadi.simulation.runner, "simulate", refuse)
    ran = run(capsys, *THRUST, "--json")
    assert ran.code == 2 and ran.err == "uv-casadi: error: method must be rk4\n"
    assert_json_error(ran, None)


def write_file(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_thrust_file_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    missing = write_file(tmp_path / "m.csv", "t,f1,f2,f3\n0,1,1,1\n1,1,1,1\n")
    code, _, err = run(capsys, "simulate", "--thrust-file", str(missing))
    assert code == 2 and "--thrust-file" in err and "f4" in err
    backwards = write_file(tmp_path / "b.csv", "t,f1,f2,f3,f4\n0,1,1,1,1\n1,1,1,1,1\n0.5,1,1,1,1\n")
    code, _, err = run(capsys, "simulate", "--thrust-file", str(backwards))
    assert code == 2 and "strictly increasing" in err
    uneven = write_file(tmp_path / "u.csv", "t,f1,f2,f3,f4\n0,1,1,1,1\n1,1,1,1,1\n")
    code, _, err = run(capsys, "simulate", "--thrust-file", str(uneven), "--dt", "0.3")
    assert code == 2 and "--dt" in err
    code, _, err = run(capsys, "simulate", "--thrust-file", str(tmp_path / "absent.csv"))
    assert code == 2 and "--thrust-file" in err
    ran = run(capsys, "simulate", "--thrust-file", str(uneven), "--t-final", "1")
    assert_bad_input(ran, "--t-final")
    assert "--thrust-file" in ran.err


@pytest.mark.parametrize("flag", ["--thrust-file", "--params"])
def test_binary_junk_is_not_a_text_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, flag: str
) -> None:
    junk = tmp_path / "junk"
    junk.write_bytes(b"t,f1\n\x00\xff\xfe\x89PNG\r\n\x1a\n" + bytes(range(256)))
    argv = (
        ["--thrust-file", str(junk)] if flag == "--thrust-file" else [*THRUST[1:], flag, str(junk)]
    )
    ran = run(capsys, "simulate", *argv, "--json")
    assert_bad_input(ran, flag)
    assert ran.err.startswith(f"uv-casadi: error: argument {flag}: ")
    assert "is not a text file" in ran.err
    assert_json_error(ran, flag)


def test_negative_values_work_as_typed(capsys: pytest.CaptureFixture[str]) -> None:
    ran = run(capsys, "simulate", "--thrust", "-10,10,-10,10", "--t-final", "1",
              "--x0", "-1,0,0,-5,0,0,0,0,0,0,0,-3", "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    data = ran.json()
    assert data["status"] == "ok" and data["steps"] == 100
    ran = run(capsys, "simulate", "--thrust", "0,0,0,0", "--t-final", "1", "--model", "full",
              "--current", "-0.5,0,0", "--x0", "-1,0,0,0,0,0,0,0,0,0,0,0", "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    assert ran.json()["final_state"]["x"] < -1.0  # from x = -1, carried by the current


def test_simulate_writes_csv_png_and_sidecars(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    ran = run(capsys, "simulate", "--thrust", "14,21,33,22", "--t-final", "5",
              "--model", "restoring", "--x0", "0,0,0,10,0,30,0,0,0,0,0,0",
              "--out", str(csv), "--plot", str(png), "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    data = ran.json()
    assert data["files"] == [str(csv), str(png)]
    assert csv.read_text().startswith(HEADER)
    assert png.read_bytes()[:4] == b"\x89PNG"
    side = json.loads((tmp_path / "run.csv.json").read_text())
    assert side["model"]["terms"] == ["restoring"] and side["params"]["mass"] == 28.6
    assert side["version"] and side["integrator"]["dt"] == 0.01
    assert "wall_time_s" not in side["integrator"]
    assert json.loads((tmp_path / "run.png.json").read_text())["file"] == "run.png"
    # degrees on the command line, radians in the file
    traj = Trajectory.from_csv(csv)
    assert traj["phi"][0] == pytest.approx(np.radians(10)) and traj["psi"][0] == pytest.approx(
        np.radians(30)
    )
    np.testing.assert_allclose(list(data["final_state"].values()), traj.state[-1], rtol=1e-15)
    # the same run from Python
    x0 = np.radians([0, 0, 0, 10, 0, 30, 0, 0, 0, 0, 0, 0])
    x0[:3] = 0
    ref = simulate(build_model(terms="restoring"), [14, 21, 33, 22], t_final=5.0, x0=x0)
    np.testing.assert_allclose(traj.state, ref.state, rtol=0, atol=STATE_ATOL)


def test_text_output_says_where_the_run_ended(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    csv = tmp_path / "t.csv"
    ran = run(capsys, "simulate", "--thrust", "10,10,10,10", "--t-final", "1", "--model", "ideal",
              "--out", str(csv))  # fmt: skip
    assert ran.code == 0, ran.err
    assert ran.out.startswith("t = 1 s: position (") and f"wrote {csv}" in ran.out


def test_thrust_file_round_trip(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A trajectory CSV re-simulates as it is, its first row giving x0."""
    first = tmp_path / "a.csv"
    code, _, err = run(capsys, "simulate", "--thrust", "14,21,33,22", "--t-final", "2",
                       "--x0", "1,2,3,5,5,5,0.1,0,0,1,2,3", "--out", str(first))  # fmt: skip
    assert code == 0, err
    again = tmp_path / "b.csv"
    code, _, err = run(capsys, "simulate", "--thrust-file", str(first), "--out", str(again))
    assert code == 0, err
    a, b = Trajectory.from_csv(first), Trajectory.from_csv(again)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.thrust, b.thrust)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=RE_SIMULATED_ATOL)
    # a finer --dt holds each row over several steps
    ran = run(capsys, "simulate", "--thrust-file", str(first), "--dt", "0.005", "--json")
    assert ran.code == 0, ran.err
    assert ran.json()["steps"] == 400
    np.testing.assert_allclose(
        list(ran.json()["final_state"].values()), a.state[-1], rtol=0, atol=HALF_STEP_ATOL
    )


def test_euler_singularity_exits_1_and_says_when(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "simulate", "--thrust", "14,14,22,22", "--model", "ideal",
                       "--kinematics", "euler", "--x0", "0,0,0,0.05,0,0,0,0,0,0,0,0")  # fmt: skip
    assert code == 1
    assert (
        re.search(r"at t = 3\.[45]\d* s", err)
        and "quaternion" in err
        and len(err.strip().splitlines()) == 1
    )


def test_non_finite_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    ran = run(capsys, "simulate", "--thrust", "1e308,1e308,1e308,1e308", "--json")
    assert ran.code == 1 and "non-finite" in ran.err
    report = ran.json()
    assert report["status"] == "numerical_failure"
    assert report["exit_code"] == 1 and report["argument"] is None
    assert report["time"] == pytest.approx(0.01) and report["message"] in ran.err


def test_current_on_the_command_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out_csv = tmp_path / "drift.csv"
    argv = ["simulate", "--thrust", "0,0,0,0", "--model", "full", "--current", "0.5,0,0"]
    code, _, err = run(capsys, *argv, "--t-final", "20", "--out", str(out_csv))
    assert code == 0, err
    traj = Trajectory.from_csv(out_csv)
    p = build_model(terms="full").params
    c = 0.5 * p.rho * p.cd_axial * np.pi * p.hull_radius**2
    u_closed = 0.5 - 0.5 / (1 + c * 0.5 * 20.0 / (p.mass + p.added_mass_diagonal[0]))
    assert traj["u"][-1] == pytest.approx(u_closed, rel=1e-9) and traj["x"][-1] > 4.0
    side = json.loads((tmp_path / "drift.csv.json").read_text())
    assert side["current"] == [0.5, 0.0, 0.0] and side["model"]["preset"] == "full"


def test_full_model_with_thruster_lag_writes_actual_thrust(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "lag.toml"
    path.write_text("[thrusters]\ntime_constant = 0.5\nthrust_max = 30\n")
    out_csv = tmp_path / "lag.csv"
    code, _, err = run(capsys, "simulate", "--thrust", "40,40,40,40", "--model", "full",
                       "--params", str(path), "--t-final", "2", "--out", str(out_csv))  # fmt: skip
    assert code == 0, err
    header = out_csv.read_text().splitlines()[0]
    assert header.startswith(HEADER + ",f1_actual,f2_actual,f3_actual,f4_actual")
    traj = Trajectory.from_csv(out_csv)
    assert traj["f1"][-1] == 40.0 and traj["f1_actual"][-1] == pytest.approx(
        30 * (1 - np.exp(-4.0)), rel=1e-6
    )


def test_a_run_too_long_or_too_big_for_the_disk_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """1e9 s at 0.01 s: refused in words before any work; a CSV larger than the free disk too."""
    ran = run(capsys, "simulate", "--thrust", "1,1,1,1", "--t-final", "1e9")
    assert_bad_input(ran, "--t-final")
    assert "steps" in ran.err
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _: usage(10**9, 0, 10**6))
    out = tmp_path / "big.csv"
    ran = run(capsys, "simulate", "--thrust", "1,1,1,1", "--t-final", "100", "--out", str(out))
    assert_bad_input(ran, "--t-final")
    assert "GB free" in ran.err and not out.exists()
