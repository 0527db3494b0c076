"""LQR autopilot in closed loop on the nonlinear model; linear against nonlinear."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from uv_casadi import InputError, Trajectory, VehicleModel, VehicleParams, build_model, simulate
from uv_casadi.analysis import depth_heading_manoeuvre, design_autopilot, linearize, trim_cruise

DEPTH_TOL = 0.05  # m
HEADING_TOL = np.radians(0.5)
SPEED_TOL = 0.01  # m/s
ROLL_MAX = np.radians(5)  # roll is damped, not steered: it stays this small
SETTLE = 30.0  # s
FIRST_ORDER = 0.05  # |nonlinear - linear| / |linear| for thrust steps up to 0.2 N
SECOND_ORDER_RATIO = 0.1  # halving eps divides the error by 4 to this (relative)


@pytest.fixture(scope="module")
def limited_full() -> VehicleModel:
    return build_model(VehicleParams(thrust_min=-40.0, thrust_max=40.0), terms="full")


def test_depth_and_heading_change(limited_full: VehicleModel) -> None:
    pilot, traj = depth_heading_manoeuvre(limited_full, 1.0, depth_change=2.0,
                                          heading_change=np.radians(30), t_final=40.0)  # fmt: skip
    assert isinstance(traj, Trajectory)
    assert np.all(np.real(pilot.closed_loop_poles) < 0)
    after = traj.t >= SETTLE
    assert np.max(np.abs(traj["z"][after] - 2.0)) < DEPTH_TOL
    assert np.max(np.abs(traj["psi"][after] - np.radians(30))) < HEADING_TOL
    assert np.max(np.abs(traj["u"][after] - 1.0)) < SPEED_TOL
    assert np.max(np.abs(traj["phi"])) < ROLL_MAX
    assert traj.thrust.min() >= -40.0 and traj.thrust.max() <= 40.0
    assert traj.meta["integrator"]["steps"] == 4000


def test_linear_model_agrees_to_first_order() -> None:
    """A thrust step eps from trim: |nonlinear - linear| = O(eps^2)."""
    model = build_model(terms="full")
    trim = trim_cruise(model, 1.0)
    sys = linearize(model, trim.state, trim.thrust)
    a, b = np.asarray(sys.A), np.asarray(sys.B)
    step = np.array([1.0, -0.5, 0.3, 0.8])
    t_end = 1.0
    n = a.shape[0]
    # exact zero-order-hold response of the linear model
    big = expm(np.block([[a, b], [np.zeros((4, n + 4))]]) * t_end)
    errors = []
    for eps in (0.2, 0.1, 0.05):
        lin = big[:n, n:] @ (eps * step)
        traj = simulate(model, trim.thrust + eps * step, t_final=t_end, dt=0.001, x0=trim.state)
        nonlin = traj.state[-1] - trim.state
        nonlin[0] -= trim.state[6] * t_end  # the trim itself moves on at U
        errors.append(np.max(np.abs(nonlin - lin)))
        assert np.max(np.abs(nonlin - lin)) < FIRST_ORDER * np.max(np.abs(lin))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=SECOND_ORDER_RATIO, atol=0)  # second order


def test_design_refuses_impossible_cruise() -> None:
    with pytest.raises(InputError, match="cannot cruise"):
        design_autopilot(build_model(VehicleParams(buoyancy=275.0), terms="restoring"), 1.0)
    with pytest.raises(InputError, match="speed"):
        design_autopilot(build_model(terms="full"), 0.0)
    with pytest.raises(InputError, match="weights"):
        design_autopilot(build_model(terms="full"), 1.0, weights={"x": 1.0})


def test_the_manoeuvre_interpreted_is_the_compiled_one(limited_full: VehicleModel) -> None:
    """compiled=False steps the same RK4 interpreted: the same run to rounding."""
    runs = {
        flag: depth_heading_manoeuvre(limited_full, 1.0, t_final=10.0, compiled=flag)[1]
        for flag in (True, False)
    }
    assert runs[True].meta["integrator"]["compiled"] is True
    assert runs[False].meta["integrator"]["compiled"] is False
    np.testing.assert_allclose(runs[False].state, runs[True].state, rtol=0, atol=1e-12)
    np.testing.assert_allclose(runs[False].thrust, runs[True].thrust, rtol=0, atol=1e-12)
    assert np.ptp(runs[True]["z"]) > 0.5  # the run manoeuvres: there is something to agree on
    with pytest.raises(InputError, match="compiled"):
        depth_heading_manoeuvre(limited_full, 1.0, t_final=1.0, compiled="no")  # type: ignore[arg-type]
