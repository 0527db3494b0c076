"""A hull in a current: Galilean invariance, and a hull spinning as it drifts with the water.

The current enters through the relative velocity nu_r = nu - [R^T v_c; 0] of
the added-mass, Coriolis (C_A) and damping terms, plus M_A nu_c_dot, where
nu_c_dot = [-omega x R^T v_c; 0] is the body-frame rate of change of a
current constant in NED (it turns with the hull).  These tests turn the hull
in a current, so a model that evaluates C_A at nu instead of nu_r, drops the
M_A nu_c_dot term, or flips its sign fails them.
"""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import VehicleParams, build_model, simulate
from uv_casadi.model.kinematics import rotation_matrices

GALILEAN = 1e-7  # two RK4 runs of the same relative motion, dt = 2.5 ms over 10 s: they
# differ by the integration error alone (16x less for each halving of dt; at most 4e-8 here)
CLOSED_FORM = 1e-10
CURRENT = np.array([0.25, -0.15, 0.05])  # NED, m/s

WITH_CORIOLIS = [
    ["coriolis", "current"],
    ["added_mass", "coriolis", "current"],
    ["coriolis", "damping", "current"],
    ["restoring", "added_mass", "coriolis", "current"],
    ["restoring", "added_mass", "coriolis", "damping", "current"],  # full
]


def turning_thrust(n: int, dt: float) -> np.ndarray:
    """A profile that pitches and yaws the hull back and forth (N)."""
    t = np.arange(n) * dt
    base = np.array([6.0, 6.0, 7.1, 7.1])
    pitch = 3.0 * np.sin(0.7 * t)[:, None] * np.array([1, 1, -1, -1])
    yaw = 2.5 * np.sin(0.45 * t + 0.3)[:, None] * np.array([1, -1, -1, 1])
    return base + pitch + yaw


@pytest.mark.parametrize("terms", WITH_CORIOLIS, ids=lambda t: "+".join(t))
@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
def test_galilean_invariance(terms: list[str], kinematics: str) -> None:
    """Started at nu_r0 + [R0^T c; 0] in a current c, the hull moves through the water as
    it would from nu_r0 in still water: same attitude, nu - [R^T c; 0] the same, and its
    position moved by c t."""
    dt, n = 0.0025, 4000
    still = build_model(VehicleParams(), terms=terms, kinematics=kinematics)
    moving = build_model(VehicleParams(current=tuple(CURRENT)), terms=terms, kinematics=kinematics)
    x0 = np.zeros(12)
    x0[3:6] = [0.1, -0.2, 0.4]
    x0[6:12] = [0.6, 0.05, -0.03, 0.02, 0.05, -0.1]
    thrust = turning_thrust(n, dt)
    ref = simulate(still, thrust, dt=dt, x0=x0)
    start = x0.copy()
    start[6:9] += rotation_matrices(x0[3:6][None, :])[0].T @ CURRENT
    run = simulate(moving, thrust, dt=dt, x0=start)
    assert np.ptp(ref.state[:, 5]) > 0.3 and np.ptp(ref.state[:, 4]) > 0.1  # it does turn
    rot = rotation_matrices(run.state[:, 3:6])
    water = np.einsum("kji,j->ki", rot, CURRENT)  # R(t)^T c
    np.testing.assert_allclose(run.state[:, 3:6], ref.state[:, 3:6], rtol=0, atol=GALILEAN)
    np.testing.assert_allclose(run.state[:, 6:9] - water, ref.state[:, 6:9], rtol=0, atol=GALILEAN)
    np.testing.assert_allclose(run.state[:, 9:12], ref.state[:, 9:12], rtol=0, atol=GALILEAN)
    np.testing.assert_allclose(
        run.position, ref.position + run.t[:, None] * CURRENT, rtol=0, atol=GALILEAN
    )


@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
def test_a_hull_spinning_at_rest_in_the_water_drifts_with_it(kinematics: str) -> None:
    """No velocity through the water, a yaw rate r0: no force or moment acts (the Munk
    moment needs a velocity through the water), so the hull turns at r0 while its body-frame
    velocity R^T c turns with it and its position moves by c t.  Closed form:
    psi = psi0 + r0 t, position = c t, nu = [R(t)^T c; 0, 0, r0]."""
    r0, psi0 = 0.3, 0.2
    c = np.array([0.3, 0.1, 0.0])
    model = build_model(VehicleParams(current=tuple(c)),
                        terms=["restoring", "added_mass", "coriolis", "current"],
                        kinematics=kinematics)  # fmt: skip
    x0 = np.zeros(12)
    x0[5] = psi0
    x0[6:9] = rotation_matrices(x0[3:6][None, :])[0].T @ c
    x0[11] = r0
    traj = simulate(model, np.zeros(4), t_final=10.0, dt=0.01, x0=x0)
    psi = np.angle(np.exp(1j * (psi0 + r0 * traj.t)))
    np.testing.assert_allclose(traj.state[:, 5], psi, rtol=0, atol=CLOSED_FORM)
    np.testing.assert_allclose(traj.position, traj.t[:, None] * c, rtol=0, atol=CLOSED_FORM)
    rot = rotation_matrices(traj.state[:, 3:6])
    np.testing.assert_allclose(traj.state[:, 6:9], np.einsum("kji,j->ki", rot, c),
                               rtol=0, atol=CLOSED_FORM)  # fmt: skip
    np.testing.assert_allclose(traj.state[:, 11], r0, rtol=0, atol=CLOSED_FORM)
    np.testing.assert_allclose(traj.state[:, [3, 4, 9, 10]], 0.0, rtol=0, atol=CLOSED_FORM)
