"""``uv-casadi plan`` through main([...]): plans, re-simulation, exit codes, checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import uv_casadi.ocp
from uv_casadi import CompilerWarning, Trajectory
from uv_casadi.cli import plan as plan_command
from uv_casadi.errors import InputError

from .cli_run import assert_bad_input, assert_json_error, run

TARGET_POSITION_TOL = 0.01  # m: the plan re-simulated at a coarser step reaches its target
TARGET_YAW_TOL = 0.5  # deg
SOLVER_COST_RTOL = 1e-6  # IPOPT and FATROP solve the same NLP
QUICK = ("--intervals", "20", "--substeps", "1", "--model", "ideal")  # a plan in ~20 ms


def test_plan_writes_a_csv_that_re_simulates(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_csv, png = tmp_path / "plan.csv", tmp_path / "plan.png"
    ran = run(capsys, "plan", "--target", "6,-3,1,0,0,-30", "--intervals", "40",
              "--substeps", "2", "--obstacle", "3,-1.5,0.5,0.5", "--out", str(out_csv),
              "--plot", str(png), "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    data = ran.json()
    assert data["status"] == "ok" and data["solver_status"] == "Solve_Succeeded"
    assert data["files"] == [str(out_csv), str(png)]
    assert png.read_bytes()[:4] == b"\x89PNG"
    side = json.loads((tmp_path / "plan.csv.json").read_text())
    assert side["planner"]["intervals"] == 40 and side["obstacles"] == [[3.0, -1.5, 0.5, 0.5]]
    assert side["target"][5] == pytest.approx(np.radians(-30), rel=1e-15, abs=0)
    ran = run(capsys, "simulate", "--thrust-file", str(out_csv), "--dt", "0.05", "--json")
    assert ran.code == 0, ran.err
    end = ran.json()["final_state"]
    assert np.hypot(end["x"] - 6, end["y"] + 3) < TARGET_POSITION_TOL
    assert abs(end["z"] - 1) < TARGET_POSITION_TOL
    assert abs(np.degrees(end["psi"]) + 30) < TARGET_YAW_TOL


def test_plan_with_fatrop_gives_the_ipopt_plan(capsys: pytest.CaptureFixture[str]) -> None:
    base = ["plan", "--target", "6,-3,1,0,0,-30", "--intervals", "40", "--substeps", "2",
            "--json"]  # fmt: skip
    ran = run(capsys, *base)
    assert ran.code == 0, ran.err
    ran_f = run(capsys, *base, "--solver", "fatrop")
    assert ran_f.code == 0, ran_f.err
    by_ipopt, by_fatrop = ran.json(), ran_f.json()
    assert by_fatrop["solver_status"] == "Solve_Succeeded"
    assert by_fatrop["cost"] == pytest.approx(by_ipopt["cost"], rel=SOLVER_COST_RTOL)


def test_plan_compiled_without_a_compiler_still_plans(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(CompilerWarning, match="interpreter"):
        ran = run(capsys, "plan", "--target", "4,0,0,0,0,0", *QUICK, "--compiled", "--json")
    assert ran.code == 0, ran.err
    assert ran.json()["status"] == "ok"


def test_negative_values_as_typed_and_the_text_output(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_csv = tmp_path / "p.csv"
    ran = run(capsys, "plan", "--target", "-4,-1,0,0,0,-10", "--start", "-1,0,0,0,0,0",
              "--thrust-min", "-30", "--waypoint", "-2,-0.5,0", "--depth-window", "-1,1",
              "--target-tol", "0.01,1", *QUICK, "--out", str(out_csv))  # fmt: skip
    assert ran.code == 0, ran.err
    assert ran.out.startswith("plan: converged") and f"wrote {out_csv}" in ran.out
    traj = Trajectory.from_csv(out_csv)
    assert traj["x"][0] == -1 and traj["x"][-1] == pytest.approx(-4, abs=0.011)
    assert traj["psi"][-1] == pytest.approx(np.radians(-10), abs=np.radians(1.01))
    assert np.all(traj.thrust >= -30 - 1e-6)


@pytest.mark.parametrize(
    ("argv", "code", "says"),
    [
        (["plan", "--target", "5,0,0,0,0,0", "--thrust-min", "0", "--model", "ideal"], 3,
         "surge speed can only grow"),
        (["plan", "--target", "500,0,0,0,0,0", "--t-final", "10"], 3, "too far"),
        (["plan", "--target", "0,18,0,0,0,0", "--t-final", "4", "--intervals", "30",
          "--substeps", "2", "--model", "ideal"], 3, "infeasible"),
        (["plan", "--target", "5,0,0"], 2, "--target"),
        (["plan"], 2, "--target"),
        (["plan", "--target", "5,0,0,0,0,0", "--thrust-min", "10", "--thrust-max", "5"], 2,
         "--thrust-min"),
        (["plan", "--target", "5,0,0,0,0,0", "--objective", "time"], 2, "--objective"),
        (["plan", "--target", "5,0,0,0,0,0", "--objective", "speed", "--free-time"], 2,
         "--objective"),
        (["plan", "--target", "5,0,0,0,0,0", "--obstacle", "1,2,3,-1"], 2, "--obstacle"),
        (["plan", "--target", "5,0,0,0,0,0", "--obstacle", "1,2,3"], 2, "--obstacle"),
        (["plan", "--target", "5,0,0,0,0,0", "--start", "1,2"], 2, "--start"),
        (["plan", "--target", "-5,0,0,0,0,0", "--depth-window", "3,1"], 2, "--depth-window"),
        (["plan", "--target", "5,0,0,0,0,0", "--intervals", "1"], 2, "--intervals"),
        (["plan", "--target", "5,0,0,0,0,0", "--intervals", "2.5"], 2, "--intervals"),
        (["plan", "--target", "5,0,0,0,0,0", "--substeps", "0"], 2, "--substeps"),
        (["plan", "--target", "5,0,0,0,0,0", "--waypoint", "1,1,0,1.5"], 2, "--waypoint"),
        (["plan", "--target", "5,0,0,0,0,0", "--target-tol", "-1,1"], 2, "--target-tol"),
        (["plan", "--target", "5,0,0,0,0,0", "--rate-max", "0"], 2, "--rate-max"),
        (["plan", "--target", "5,0,0,0,0,0", "--end-speed-tol", "-1"], 2, "--end-speed-tol"),
        (["plan", "--target", "5,0,0,0,0,0", "--current", "0.1,0,0"], 2, "--current"),
        (["plan", "--target", "5,0,0,0,0,0", "--solver", "snopt"], 2, "--solver"),
        (["plan", "--target", "5,0,0,0,0,0", "--solver", "fatrop", "--free-time"], 2,
         "--solver"),
        (["plan", "--target", "5,0,0,0,0,0", "--solver", "fatrop", "--rate-max", "5"], 2,
         "--solver"),
        (["plan", "--target", "5,0,0,0,0,0", "--t-final", "5", "--free-time"], 2, "--free-time"),
        (["plan", "--target", "5,0,0,0,0,0", "--free-time", "--time-weight", "0"], 2,
         "--time-weight"),
        (["plan", "--target", "5,0,0,0,0,0", "--free-time", "--time-weight", "inf"], 2,
         "--time-weight"),
        (["plan", "--target", "5,0,0,0,0,0", "--time-weight", "5"], 2, "--time-weight"),
        (["plan", "--target", "5,0,0,0,0,0", "--time-weight", "inf"], 2, "--time-weight"),
        (["plan", "--target", "5,0,0,0,0,0", "--free-time", "--objective", "time",
          "--time-weight", "5"], 2, "--time-weight"),
        (["plan", "--target", "5,0,0,0,0,0", "--t-final", "-1"], 2, "--t-final"),
        (["plan", "--target", "5,0,0,0,0,0", "--thrust-max", "nan"], 2, "--thrust-max"),
        (["plan", "--target", "5,0,0,0,0,0", "--out", "/nonexistent/p.csv"], 2, "--out"),
        (["plan", "--target", "5,0,0,0,0,0", "--plot", "/nonexistent/p.png"], 2, "--plot"),
    ],
)  # fmt: skip
def test_plan_exit_codes(
    capsys: pytest.CaptureFixture[str], argv: list[str], code: int, says: str
) -> None:
    ran = run(capsys, *argv, "--json")
    got, err = ran.code, ran.err
    assert got == code and says in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err
    report = ran.json()  # and one JSON object on stdout
    assert report["exit_code"] == code and report["message"] in err
    if code == 2:
        assert report["status"] == "error" and report["argument"] == says
    elif report["status"] == "refused":  # before solving, for a stated reason
        assert err.startswith("uv-casadi: cannot plan this: ") and report["argument"] is None
    else:  # solved, no plan: the solver's summary, nothing presented as a solution
        assert report["status"] == "failed" and err.startswith("uv-casadi: no plan: ")
        assert report["command"] == "plan" and report["solver_status"] != "Solve_Succeeded"
        assert "position" not in report and "files" not in report


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--intervals", "1"], "--intervals"),
        (["--substeps", "0"], "--substeps"),
        (["--thrust-max", "nan"], "--thrust-max"),
        (["--thrust-min", "10", "--thrust-max", "5"], "--thrust-min"),
        (["--rate-max", "-1"], "--rate-max"),
        (["--solver", "snopt"], "--solver"),
        (["--objective", "time"], "--objective"),
        (["--waypoint", "1,1,0,1.5"], "--waypoint"),
        (["--depth-window", "3,1"], "--depth-window"),
        (["--obstacle", "1,2,3,-1"], "--obstacle"),
    ],
)
def test_the_planner_checks_and_the_flag_is_named(
    capsys: pytest.CaptureFixture[str], argv: list[str], flag: str
) -> None:
    """The Planner's InputError names its keyword; the command line names the flag."""
    ran = run(capsys, "plan", "--target", "5,0,0,0,0,0", *argv, "--json")
    assert_bad_input(ran, flag)
    assert ran.err.startswith(f"uv-casadi: error: argument {flag}: ")
    assert_json_error(ran, flag)


@pytest.mark.parametrize(("argument", "flag"), sorted(plan_command.FLAGS.items()))
def test_every_keyword_of_the_table_names_its_flag(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    argument: str,
    flag: str,
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise InputError(argument, "is not what was expected")

    monkeypatch.setattr(uv_casadi.ocp, "Planner", refuse)
    ran = run(capsys, "plan", "--target", "5,0,0,0,0,0")
    note = " (angles in radians)" if argument in plan_command.IN_RADIANS else ""
    assert ran.err == f"uv-casadi: error: argument {flag}: is not what was expected{note}\n"


def test_time_weight_needs_free_time(capsys: pytest.CaptureFixture[str]) -> None:
    """Without --free-time the weight was once ignored in silence; now it is refused."""
    ran = run(capsys, "plan", "--target", "5,0,0,0,0,0", "--time-weight", "5", "--json")
    assert_bad_input(ran, "--time-weight")
    assert ran.err.endswith("with --free-time; it needs --free-time\n")
    assert_json_error(ran, "--time-weight")
    ran = run(capsys, "plan", "--target", "5,0,0,0,0,0", "--free-time", "--objective", "time",
              "--time-weight", "5")  # fmt: skip
    assert_bad_input(ran, "--time-weight")
    assert ran.err.endswith("it is not for --objective time\n")


def test_an_attitude_typed_in_degrees_is_quoted_in_radians(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """-5 deg of --target-tol comes back as the planner's -0.0873: the message says radians."""
    ran = run(capsys, "plan", "--target", "5,0,0,0,0,0", "--target-tol", "0.1,-5", *QUICK)
    assert_bad_input(ran, "--target-tol")
    assert ran.err.startswith("uv-casadi: error: argument --target-tol: ")
    assert "-0.0872664" in ran.err and ran.err.endswith(" (angles in radians)\n")
    assert {"target", "x0", "target_tolerance"} <= plan_command.IN_RADIANS
