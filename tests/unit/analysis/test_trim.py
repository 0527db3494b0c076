"""Cruise trim: minimum-norm thrusts, level or pitched, from the model itself."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import InputError, VehicleParams, build_model, simulate
from uv_casadi.analysis import trim_cruise

BALANCE = 1e-12  # the level trim's thrusts against the drag and moment balance
PITCHED = 1e-9  # the pitched trim's heave balance (a root found numerically)
PITCHED_RESIDUAL = 1e-10  # the pitched trim's equations, solved numerically
HOLD = 1e-10  # m/s, rad/s: the trim held over 5 s of simulation


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_full_model_level_trim_balances_drag(speed: float) -> None:
    p = VehicleParams()
    model = build_model(p, terms="full")
    trim = trim_cruise(model, speed)
    assert trim.success and trim.pitch == 0.0 and trim.residual < BALANCE
    drag = 0.5 * p.rho * p.cd_axial * np.pi * p.hull_radius**2 * speed**2
    f = trim.thrust
    assert f.sum() == pytest.approx(drag, rel=BALANCE, abs=0)
    # no pitch or yaw moment: the lower pair pushes harder, by (d + h/2) / (d - h/2)
    assert f[0] == pytest.approx(f[1], rel=BALANCE, abs=0)
    assert f[2] == pytest.approx(f[3], rel=BALANCE, abs=0)
    assert f[2] / f[0] == pytest.approx(
        (p.d + p.h_thruster / 2) / (p.d - p.h_thruster / 2), rel=BALANCE, abs=0
    )
    # minimum norm: orthogonal to the thrust combination that does nothing
    assert f @ np.array([1, -1, 1, -1]) == pytest.approx(0.0, rel=0, abs=BALANCE)


def test_trim_holds_in_simulation() -> None:
    model = build_model(terms=["restoring", "added_mass", "damping"])
    trim = trim_cruise(model, 1.5)
    traj = simulate(model, trim.thrust, t_final=5.0, x0=trim.state)
    np.testing.assert_allclose(traj.nu, np.tile(trim.state[6:], (len(traj), 1)), rtol=0, atol=HOLD)


def test_heavy_vehicle_trims_nose_up() -> None:
    p = VehicleParams(buoyancy=275.0)
    model = build_model(p, terms="full")
    trim = trim_cruise(model, 1.0)
    assert trim.success and trim.residual < PITCHED_RESIDUAL
    assert 0 < trim.pitch < np.radians(30)
    u, w = trim.state[6], trim.state[8]
    heave_drag = 0.5 * p.rho * p.cd_crossflow * 2 * p.hull_radius * p.length * w * abs(w)
    body_lift = 0.5 * p.rho * (2 * p.hull_radius) ** 2 * p.cl_body * np.hypot(u, 0.01) * w
    weight = (p.weight - p.buoyancy_force) * np.cos(trim.pitch)
    assert heave_drag + body_lift == pytest.approx(weight, rel=PITCHED, abs=0)


def test_drag_free_cruise_is_coasting_and_impossible_when_heavy() -> None:
    for preset in ("ideal", "restoring"):
        trim = trim_cruise(build_model(terms=preset), 1.0)
        assert trim.success and np.all(trim.thrust == 0)
    trim = trim_cruise(build_model(VehicleParams(buoyancy=275.0), terms="restoring"), 1.0)
    assert not trim.success and "W - B" in trim.message


def test_trim_respects_thruster_limits() -> None:
    model = build_model(VehicleParams(thrust_max=1.0), terms="full")
    trim = trim_cruise(model, 2.0)
    assert not trim.success and "limits" in trim.message


def test_bad_speed() -> None:
    with pytest.raises(InputError, match="speed"):
        trim_cruise(build_model(), -1.0)


def test_an_absurd_speed_is_refused_before_it_overflows() -> None:
    """Issue 13: linearize --speed 1e160 ended in an OverflowError traceback."""
    with pytest.raises(InputError) as info:
        trim_cruise(build_model(terms="ideal"), 1e160)
    assert info.value.argument == "speed" and "at most 100 m/s" in info.value.detail
