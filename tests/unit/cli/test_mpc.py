"""``uv-casadi mpc``: the closed loop from the command line."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from .cli_run import HEADER, assert_bad_input, run

SHORT = ["--target", "1,0.5,0,0,0,10", "--t-final", "6", "--plan-time", "4", "--horizon", "3",
         "--intervals", "15", "--sensors", "perfect", "--quiet", "--hold-from", "5"]  # fmt: skip


@pytest.mark.slow
def test_mpc_writes_the_csv_sidecar_figure_and_json(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out, fig = tmp_path / "run.csv", tmp_path / "run.png"
    ran = run(capsys, "mpc", *SHORT, "--current", "0.05,0,0", "--thrust-gain", "1.02,1,1,1",
              "--out", str(out), "--plot", str(fig), "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    report = ran.json()
    assert report["status"] == "ok" and report["steps"] == 60
    assert report["hold_position_error_m"] < 0.1
    # the same hold axis by axis: the distance lies between its largest part and their norm
    axis = report["hold_error_by_axis"]
    lin = np.array([axis["along_m"], axis["across_m"], axis["depth_m"]])
    assert lin.max() <= report["hold_position_error_m"] + 1e-12
    assert report["hold_position_error_m"] <= np.linalg.norm(lin) + 1e-12
    assert max(axis["roll_deg"], axis["pitch_deg"], axis["yaw_deg"]) <= (
        report["hold_attitude_error_deg"] * 1.05 + 1e-9  # near level: the geodesic's components
    )
    assert 0.0 <= axis["speed_m_s"] < 0.5
    assert report["solve_time_p99_s"] >= report["solve_time_median_s"] > 0
    assert report["max_abs_thrust_n"] <= 40.0
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    assert ",".join(rows[0]).startswith(HEADER)  # the true state and the thrust first
    for name in ("est_x", "actual_f1", "held_psi", "solve_time", "iterations", "flagged"):
        assert name in rows[0]
    data = np.array(rows[1:], dtype=float)
    assert data.shape[0] == 61
    # the plant's gain: the first thruster delivers 2 % more than commanded
    col = rows[0].index
    assert np.allclose(data[:-1, col("actual_f1")], 1.02 * data[:-1, col("f1")])
    assert np.isclose(data[-1, col("x")], 1.0, atol=0.1)
    sidecar = json.loads(Path(f"{out}.json").read_text())
    assert sidecar["controller"]["controller"] == "nmpc"
    # the default estimator learns the vehicle: the held heading's threshold is its
    assert sidecar["controller"]["held_heading"]["current_threshold"] == 0.01
    assert sidecar["estimator"]["estimate_thrust_lag"] is True
    assert sidecar["plant"]["current"]["velocity"] == [0.05, 0.0, 0.0]
    assert fig.stat().st_size > 10_000 and Path(f"{fig}.json").exists()
    # the sway's own weight, the package's default unless --across-weight says otherwise
    assert sidecar["controller"]["options"]["weights"]["across"] == [27000.0]
    plain = tmp_path / "plain.csv"
    ran = run(capsys, "mpc", *SHORT, "--t-final", "5", "--across-weight", "0", "--out",
              str(plain))  # fmt: skip
    assert ran.code == 0, ran.err
    side = json.loads(Path(f"{plain}.json").read_text())
    assert side["controller"]["options"]["weights"]["across"] == [0.0]


@pytest.mark.slow
def test_mpc_tracks_a_plan_file_written_by_plan(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """``plan --out`` then ``mpc --plan-file``: the plan is tracked and its end held."""
    plan_csv = tmp_path / "plan.csv"
    made = run(capsys, "plan", "--target", "1,0.5,0,0,0,10", "--t-final", "4", "--intervals",
               "20", "--out", str(plan_csv), "--json")  # fmt: skip
    assert made.code == 0, made.err
    flags = [f for f in SHORT if f not in ("--target", "1,0.5,0,0,0,10")]
    ran = run(capsys, "mpc", *flags, "--plan-file", str(plan_csv), "--json")
    assert ran.code == 0, ran.err
    report = ran.json()
    assert report["plan_file"] == str(plan_csv) and report["plan_cost"] is None
    assert report["hold_position_error_m"] < 0.1 and report["hold_attitude_error_deg"] < 5.0
    # a thrust-less trajectory is no plan; the two ways of saying what to reach exclude
    no_thrust = tmp_path / "states.csv"
    with open(plan_csv, newline="") as fh:
        rows = list(csv.reader(fh))
    keep = [i for i, name in enumerate(rows[0]) if not name.startswith("f")]
    no_thrust.write_text("\n".join(",".join(r[i] for i in keep) for r in rows) + "\n")
    assert_bad_input(run(capsys, "mpc", *flags, "--plan-file", str(no_thrust)), "--plan-file")
    assert_bad_input(run(capsys, "mpc", *SHORT, "--plan-file", str(plan_csv)), "--target")


@pytest.mark.slow
def test_mpc_estimate_lag_learns_the_plant_s_thrust_lag(capsys: pytest.CaptureFixture[str]) -> None:
    """``--estimator-learns lag``: the estimator learns the plant's ``--thrust-lag`` 0.1 s
    from the prior 0.05 s over the short run, and ``--json`` reports it; with ``none``,
    ``None``."""
    ran = run(capsys, "mpc", *SHORT, "--thrust-lag", "0.1", "--estimator-learns", "lag",
              "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    report = ran.json()
    assert abs(report["estimated_thrust_time_constant_s"] - 0.1) < 0.02
    assert report["estimated_param_factors"] is None
    assert report["hold_position_error_m"] < 0.1
    plain = run(capsys, "mpc", *SHORT, "--estimator-learns", "none", "--json")
    assert plain.code == 0 and plain.json()["estimated_param_factors"] is None


@pytest.mark.slow
def test_mpc_estimate_numbers_learns_the_plant_s_thruster_gains(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``--estimator-learns numbers``: on a plant whose gains are ``--thrust-gain
    1.04,0.96,1,1.02`` (its other numbers the controller's) the estimator's gain factors end
    within 0.025 of them over the short run (1.022, 0.969, 1.009, 0.9995; 1.027, 0.963, 1.003,
    1.006 before the NMPC's across weight, whose steadier hold excites the thrusters'
    differences less), the other numbers' within 0.01 of 1, and ``--json`` reports them; with
    ``none``, ``None``."""
    gains = [1.04, 0.96, 1.0, 1.02]
    ran = run(capsys, "mpc", *SHORT, "--thrust-gain", ",".join(map(str, gains)),
              "--estimator-learns", "numbers", "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    factors = ran.json()["estimated_param_factors"]
    for i, g in enumerate(gains):
        assert abs(factors.pop(f"thrusters.gain[{i}]") - g) < 0.025
    assert set(factors) == {"hydrodynamics.cd_axial", "hydrodynamics.cd_crossflow",
                            "hydrodynamics.damping_linear", "hydrodynamics.added_mass",
                            "hydrodynamics.cl_body", "hydrostatics.r_b[2]"}  # fmt: skip
    assert max(abs(v - 1.0) for v in factors.values()) < 0.01
    assert ran.json()["estimated_thrust_time_constant_s"] is None
    plain = run(capsys, "mpc", *SHORT, "--estimator-learns", "none", "--json")
    assert plain.code == 0 and plain.json()["estimated_param_factors"] is None


@pytest.mark.slow
def test_mpc_learning_both_lowers_the_held_heading_s_threshold(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """By default (``--estimator-learns numbers,lag``) the held heading's threshold is
    LEARNT_CURRENT_THRESHOLD (the filter's spread is honest); ``--current-threshold``
    overrides either default; the sidecar says which was used, and the filter's tuning
    (LEARNT_MODEL_ERROR, LEARNT_CURRENT_NOISE: default_estimator's for a filter that learns
    the vehicle; the others' with the lag alone)."""
    from uv_casadi.closedloop import DEFAULT_CURRENT_NOISE
    from uv_casadi.control import (
        DEFAULT_CURRENT_THRESHOLD,
        LEARNT_CURRENT_NOISE,
        LEARNT_CURRENT_THRESHOLD,
        LEARNT_MODEL_ERROR,
        MISMATCH_MODEL_ERROR,
    )

    told = " ".join(run(capsys, "mpc", "--help").out.split())  # the help names the constants
    assert f"{DEFAULT_CURRENT_THRESHOLD:g} (DEFAULT_CURRENT_THRESHOLD)" in told
    assert f"{LEARNT_CURRENT_THRESHOLD:g} (LEARNT_CURRENT_THRESHOLD)" in told
    assert "default numbers,lag" in told
    for extra, want in (
        ([], LEARNT_CURRENT_THRESHOLD),
        (["--current-threshold", "0.02"], 0.02),
        (["--estimator-learns", "lag,numbers"], LEARNT_CURRENT_THRESHOLD),
    ):
        out = tmp_path / f"run{len(extra)}{want}.csv"
        ran = run(capsys, "mpc", *SHORT, "--out", str(out), *extra)
        assert ran.code == 0, ran.err
        side = json.loads(Path(f"{out}.json").read_text())
        held = side["controller"]["held_heading"]
        assert held["current_threshold"] == want
        assert held["accept_sigmas"] == 3.0 and held["release_sigmas"] == 2.0
        assert side["estimator"]["model_error"] == list(LEARNT_MODEL_ERROR)
        assert side["estimator"]["current_noise"] == LEARNT_CURRENT_NOISE
        assert side["estimator"]["estimate_thrust_lag"] is True
    out = tmp_path / "lag_alone.csv"
    ran = run(capsys, "mpc", *SHORT, "--estimator-learns", "lag", "--out", str(out))
    assert ran.code == 0, ran.err
    side = json.loads(Path(f"{out}.json").read_text())
    assert side["controller"]["held_heading"]["current_threshold"] == DEFAULT_CURRENT_THRESHOLD
    assert side["estimator"]["model_error"] == list(MISMATCH_MODEL_ERROR)
    assert side["estimator"]["current_noise"] == DEFAULT_CURRENT_NOISE
    for bad in ("", "lag,drag", "none,lag", "LAG"):  # named, before any planning
        assert_bad_input(run(capsys, "mpc", *SHORT, "--estimator-learns", bad),
                         "--estimator-learns")  # fmt: skip


def test_mpc_method_lqr_runs_the_baseline_and_judges_it_on_the_pose_it_holds(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """``--method lqr``: the time-varying LQR along the plan, in a current; the held pose
    in the CSV is the plan's end pose (the LQR does not turn into the water), which the
    hold error of ``--json`` is measured against."""
    out = tmp_path / "lqr.csv"
    ran = run(capsys, "mpc", *SHORT, "--method", "lqr", "--current", "0,0.1,0", "--out",
              str(out), "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    report = ran.json()
    assert report["method"] == "lqr" and report["flagged_steps"] == 0
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    held = np.array([[float(r[rows[0].index("held_psi")])] for r in rows[1:]])
    assert np.allclose(held, np.radians(10.0))  # SHORT's target yaw, all along
    side = json.loads(Path(f"{out}.json").read_text())
    assert side["controller"]["controller"] == "lqr"
    # the LQR takes neither numbers nor a current: by default its estimator is the plain one
    assert side["estimator"]["estimate_thrust_lag"] is False
    assert report["estimated_param_factors"] is None


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--target", "1,2"], "--target"),
        ([], "--target"),
        (["--plan-file", "/nonexistent/plan.csv"], "--plan-file"),
        (["--target", "1,0,0,0,0,0", "--method", "newton"], "--method"),
        (["--target", "1,0,0,0,0,0", "--current", "1,2"], "--current"),
        (["--target", "1,0,0,0,0,0", "--thrust-gain", "1,1"], "--thrust-gain"),
        (["--target", "1,0,0,0,0,0", "--horizon", "-1"], "--horizon"),
        (["--target", "1,0,0,0,0,0", "--out", "/proc/x.csv"], "--out"),
        (["--target", "1,0,0,0,0,0", "--current-threshold", "-0.01"], "--current-threshold"),
        (["--target", "1,0,0,0,0,0", "--current-threshold", "nan"], "--current-threshold"),
        (["--target", "1,0,0,0,0,0", "--across-weight", "-1"], "--across-weight"),
        (["--target", "1,0,0,0,0,0", "--across-weight", "inf"], "--across-weight"),
        (["--target", "1,0,0,0,0,0", "--across-weight", "abc"], "--across-weight"),
        (["--target", "1,0,0,0,0,0", "--method", "lqr", "--across-weight", "1"], "--across-weight"),
    ],
)
def test_bad_input_exits_2_naming_the_flag(
    capsys: pytest.CaptureFixture[str], argv: list[str], flag: str
) -> None:
    assert_bad_input(run(capsys, "mpc", *argv), flag)
