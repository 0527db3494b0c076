"""The command line through main([...]), and one real subprocess run."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uv_casadi import CompilerWarning, Trajectory, build_model, simulate
from uv_casadi.cli import main

HEADER = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,f1,f2,f3,f4"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["simulate", "--thrust", "14,21,33"], "--thrust"),
        (["simulate", "--thrust", "1,2,3,4,5"], "--thrust"),
        (["simulate", "--thrust", "1,2,nan,4"], "--thrust"),
        (["simulate", "--thrust", "1,2,x,4"], "--thrust"),
        (["simulate", "--thrust", "1,2,3,4", "--dt", "0"], "--dt"),
        (["simulate", "--thrust", "1,2,3,4", "--dt", "abc"], "--dt"),
        (["simulate", "--thrust", "1,2,3,4", "--t-final", "-1"], "--t-final"),
        (["simulate", "--thrust", "1,2,3,4", "--t-final", "0.015"], "--t-final"),
        (["simulate", "--thrust", "1,2,3,4", "--model", "sporty"], "--model"),
        (["simulate", "--thrust", "1,2,3,4", "--terms", "restoring,drag"], "--terms"),
        (["simulate", "--thrust", "1,2,3,4", "--kinematics", "rodrigues"], "--kinematics"),
        (["simulate", "--thrust", "1,2,3,4", "--x0", "0,0,0"], "--x0"),
        (["simulate", "--thrust", "1,2,3,4", "--out", "/nonexistent/dir/o.csv"], "--out"),
        (["simulate"], "--thrust"),
        (["simulate", "--thrust", "1,2,3,4", "--bogus"], "--bogus"),
        (["cases", "--model", "sporty"], "--model"),
        (["simulate", "--thrust", "1,2,3,4", "--current", "1,2"], "--current"),
        (["simulate", "--thrust", "1,2,3,4", "--current", "0.1,0,0"], "--current"),
        (["simulate", "--thrust", "1,2,3,4", "--params", "/nonexistent.toml"], "--params"),
        (["params", "--params", "/nonexistent.toml"], "--params"),
        (["cases", "--dt", "-1"], "--dt"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], names: str
) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert names in err and "Traceback" not in err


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


def test_negative_values_work_as_typed(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "simulate", "--thrust", "-10,10,-10,10", "--t-final", "1",
                         "--x0", "-1,0,0,-5,0,0,0,0,0,0,0,-3", "--json")  # fmt: skip
    assert code == 0, err
    data = json.loads(out)
    assert data["status"] == "ok" and data["steps"] == 100


def test_simulate_writes_csv_png_and_sidecars(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    code, out, err = run(capsys, "simulate", "--thrust", "14,21,33,22", "--t-final", "5",
                         "--model", "restoring", "--x0", "0,0,0,10,0,30,0,0,0,0,0,0",
                         "--out", str(csv), "--plot", str(png), "--json")  # fmt: skip
    assert code == 0, err
    data = json.loads(out)
    assert csv.read_text().startswith(HEADER)
    assert png.read_bytes()[:4] == b"\x89PNG"
    side = json.loads((tmp_path / "run.csv.json").read_text())
    assert side["model"]["terms"] == ["restoring"] and side["params"]["mass"] == 28.6
    assert side["version"] and side["integrator"]["dt"] == 0.01
    assert (tmp_path / "run.png.json").exists()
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
    np.testing.assert_allclose(traj.state, ref.state, rtol=0, atol=1e-12)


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
    # to rounding: x0 went through the CSV's Euler angles and back to a quaternion
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-12)
    # a finer --dt holds each row over several steps
    code, out, err = run(capsys, "simulate", "--thrust-file", str(first), "--dt", "0.005", "--json")
    assert code == 0, err
    assert json.loads(out)["steps"] == 400
    np.testing.assert_allclose(
        list(json.loads(out)["final_state"].values()), a.state[-1], rtol=0, atol=1e-6
    )  # two RK4 steps, so the two runs differ by their O(dt^4) errors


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
    code, out, err = run(capsys, "simulate", "--thrust", "1e308,1e308,1e308,1e308", "--json")
    assert code == 1 and "non-finite" in err
    assert json.loads(out)["status"] == "numerical_failure"


def test_cases_reproduce_section_6_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, "cases", "--out-dir", str(tmp_path), "--no-plot")
    assert code == 0, err
    csvs = sorted(p.name for p in tmp_path.glob("*.csv"))
    models = ("ideal", "restoring", "full")
    assert csvs == sorted(f"case{i}_{m}.csv" for m in models for i in (1, 2, 3))
    assert "case2" in out and "[14, 21, 33, 22]" in out
    assert len([ln for ln in out.splitlines() if re.match(r"case\d ", ln)]) == 9
    side = json.loads((tmp_path / "case1_ideal.csv.json").read_text())
    assert side["case"]["thrust"] == [14.0, 14.0, 22.0, 22.0]
    t = Trajectory.from_csv(tmp_path / "case3_restoring.csv")
    assert t.t[-1] == pytest.approx(20.0) and len(t) == 2001


def test_cases_plots(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, "cases", "--out-dir", str(tmp_path), "--model", "restoring",
                         "--model", "full", "--t-final", "2", "--json")  # fmt: skip
    assert code == 0, err
    assert len(list(tmp_path.glob("case?_restoring.png"))) == 3
    assert len(list(tmp_path.glob("case?_compare.png"))) == 3  # restoring against full
    assert len(json.loads(out)["runs"]) == 6


def test_real_subprocess(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("uv-casadi")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "uv_casadi"]
    ok = subprocess.run([*cmd, "simulate", "--thrust", "14,21,33,22", "--json"],
                        capture_output=True, text=True, cwd=tmp_path)  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["steps"] == 2000
    bad = subprocess.run([*cmd, "simulate", "--thrust", "1,2,3"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr


def test_params_prints_the_full_file_and_reads_it_back(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from uv_casadi import VehicleParams
    from uv_casadi.model.paramfile import load_params

    code, out, err = run(capsys, "params")
    assert code == 0, err
    path = tmp_path / "v.toml"
    path.write_text(out.replace("mass = 28.6", "mass = 30.0"))
    assert load_params(path) == VehicleParams(mass=30.0)
    code, out2, err = run(capsys, "params", "--params", str(path))
    assert code == 0 and "mass = 30.0" in out2
    code, out, err = run(capsys, "simulate", "--thrust", "10,10,10,10", "--t-final", "1",
                         "--model", "ideal", "--params", str(path), "--json")  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["final_state"]["u"] == pytest.approx(40 / 30.0, rel=1e-12)
    bad = tmp_path / "bad.toml"
    bad.write_text("[rigid_body]\nmass = -3\n")
    code, _, err = run(capsys, "simulate", "--thrust", "1,1,1,1", "--params", str(bad))
    assert code == 2 and "[rigid_body].mass" in err and len(err.strip().splitlines()) == 1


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


def test_linearize_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "linearize", "--model", "full", "--speed", "1", "--json")
    assert code == 0, err
    data = json.loads(out)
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


def test_plan_writes_a_csv_that_re_simulates(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_csv, png = tmp_path / "plan.csv", tmp_path / "plan.png"
    code, out, err = run(capsys, "plan", "--target", "6,-3,1,0,0,-30", "--intervals", "40",
                         "--substeps", "2", "--obstacle", "3,-1.5,0.5,0.5", "--out", str(out_csv),
                         "--plot", str(png), "--json")  # fmt: skip
    assert code == 0, err
    data = json.loads(out)
    assert data["status"] == "ok" and data["solver_status"] == "Solve_Succeeded"
    assert png.read_bytes()[:4] == b"\x89PNG"
    side = json.loads((tmp_path / "plan.csv.json").read_text())
    assert side["planner"]["intervals"] == 40 and side["obstacles"] == [[3.0, -1.5, 0.5, 0.5]]
    code, out, err = run(capsys, "simulate", "--thrust-file", str(out_csv), "--dt", "0.05",
                         "--json")  # fmt: skip
    assert code == 0, err
    end = json.loads(out)["final_state"]
    assert np.hypot(end["x"] - 6, end["y"] + 3) < 0.01 and abs(end["z"] - 1) < 0.01
    assert abs(np.degrees(end["psi"]) + 30) < 0.5


def test_plan_with_fatrop_gives_the_ipopt_plan(capsys: pytest.CaptureFixture[str]) -> None:
    base = ["plan", "--target", "6,-3,1,0,0,-30", "--intervals", "40", "--substeps", "2",
            "--json"]  # fmt: skip
    code, out, err = run(capsys, *base)
    assert code == 0, err
    code, out_f, err = run(capsys, *base, "--solver", "fatrop")
    assert code == 0, err
    by_ipopt, by_fatrop = json.loads(out), json.loads(out_f)
    assert by_fatrop["solver_status"] == "Solve_Succeeded"
    assert by_fatrop["cost"] == pytest.approx(by_ipopt["cost"], rel=1e-6)


def test_plan_compiled_without_a_compiler_still_plans(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(CompilerWarning, match="interpreter"):
        code, out, err = run(capsys, "plan", "--target", "4,0,0,0,0,0", "--intervals", "20",
                             "--substeps", "1", "--model", "ideal", "--compiled",
                             "--json")  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["status"] == "ok"


@pytest.mark.parametrize(
    ("argv", "code", "says"),
    [
        (["plan", "--target", "5,0,0,0,0,0", "--thrust-min", "0", "--model", "ideal"], 3,
         "surge speed can only grow"),
        (["plan", "--target", "500,0,0,0,0,0", "--t-final", "10"], 3, "too far"),
        (["plan", "--target", "0,18,0,0,0,0", "--t-final", "4", "--intervals", "30",
          "--substeps", "2", "--model", "ideal"], 3, "infeasible"),
        (["plan", "--target", "5,0,0"], 2, "--target"),
        (["plan", "--target", "5,0,0,0,0,0", "--thrust-min", "10", "--thrust-max", "5"], 2,
         "--thrust-min"),
        (["plan", "--target", "5,0,0,0,0,0", "--objective", "time"], 2, "--objective"),
        (["plan", "--target", "5,0,0,0,0,0", "--obstacle", "1,2,3,-1"], 2, "--obstacle"),
        (["plan", "--target", "5,0,0,0,0,0", "--start", "1,2"], 2, "--start"),
        (["plan", "--target", "-5,0,0,0,0,0", "--depth-window", "3,1"], 2, "--depth-window"),
        (["plan", "--target", "5,0,0,0,0,0", "--intervals", "1"], 2, "--intervals"),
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
        (["linearize", "--speed", "-1"], 2, "--speed"),
        (["linearize", "--model", "sporty"], 2, "--model"),
        (["linearize", "--model", "restoring", "--params", "/nonexistent.toml"], 2, "--params"),
    ],
)  # fmt: skip
def test_plan_exit_codes(capsys: pytest.CaptureFixture[str], argv: list[str], code: int,
                         says: str) -> None:  # fmt: skip
    got, _, err = run(capsys, *argv)
    assert got == code and says in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err
