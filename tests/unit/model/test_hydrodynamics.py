"""Hydrodynamic estimates: Lamb's k-factors, the hull strip rule, C(nu)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from uv_casadi import VehicleParams
from uv_casadi.model import coriolis_matrix, damping_vector
from uv_casadi.model.hydrodynamics import hull_strips, lamb_k_factors, spheroid_added_mass

RNG = np.random.default_rng(11)


def test_remus_100_k_factors() -> None:
    """Published values for the REMUS 100 hull as a prolate spheroid (L 1.6 m, D 0.19 m)."""
    e, k1, k2, kp = lamb_k_factors(1.6, 0.19)
    assert e == pytest.approx(0.992924, abs=5e-7)
    assert k1 == pytest.approx(0.02704, abs=5e-6)
    assert k2 == pytest.approx(0.94870, abs=5e-6)
    assert kp == pytest.approx(0.85065, abs=5e-6)


def test_k_factors_limits() -> None:
    """A near-sphere tends to k1 = k2 = 1/2, k' = 0; a needle to k1 = 0, k2 = 1."""
    _, k1, k2, kp = lamb_k_factors(1.0, 0.999)
    assert k1 == pytest.approx(0.5, abs=2e-3) and k2 == pytest.approx(0.5, abs=2e-3)
    assert kp == pytest.approx(0.0, abs=2e-3)
    _, k1, k2, _ = lamb_k_factors(1.0, 0.001)
    assert k1 < 1e-4 and k2 == pytest.approx(1.0, abs=1e-4)


def test_spheroid_added_mass_of_the_paper_hull() -> None:
    a = spheroid_added_mass(1.2, 0.2, 1025.0)
    m_s = 4 / 3 * np.pi * 1025 * 0.6 * 0.1**2
    _, k1, k2, kp = lamb_k_factors(1.2, 0.2)
    np.testing.assert_allclose(a[:3], [k1 * m_s, k2 * m_s, k2 * m_s], rtol=1e-14)
    i_s = 4 / 15 * np.pi * 1025 * 0.6 * 0.1**2 * (0.6**2 + 0.1**2)
    assert a[3] == 0.0 and a[4] == a[5] == pytest.approx(kp * i_s, rel=1e-14)
    assert VehicleParams().added_mass_diagonal == pytest.approx(a, rel=1e-14)


@pytest.mark.parametrize("n", [1, 2, 4, 8])
def test_strip_rule_spans_the_hull_exactly(n: int) -> None:
    x, w = hull_strips(1.2, n)
    assert np.all(np.abs(x) <= 0.6)
    assert w.sum() == pytest.approx(1.2, rel=1e-14)
    assert (w * x).sum() == pytest.approx(0.0, abs=1e-15)
    if n >= 2:  # |x|^3 is a cubic on each half: exact
        assert (w * np.abs(x) ** 3).sum() == pytest.approx(1.2**4 / 32, rel=1e-13)


def test_crossflow_drag_closed_forms() -> None:
    """Pure sway: Y = c L v|v|; pure yaw: N = c r|r| L^4/32 (c = rho Cd D / 2)."""
    p = VehicleParams(damping_linear=(0.0,) * 6, cl_body=0.0)
    c = 0.5 * p.rho * p.cd_crossflow * 2 * p.hull_radius
    v, r = 0.7, -0.9

    def lhs(nu: list[float]) -> np.ndarray:
        return np.array(ca.DM(damping_vector(p, ca.DM(nu)))).ravel()

    np.testing.assert_allclose(lhs([0, v, 0, 0, 0, 0]), [0, c * p.length * v * abs(v), 0, 0, 0, 0],
                               rtol=1e-13, atol=1e-14)  # fmt: skip
    yaw = lhs([0, 0, 0, 0, 0, r])
    np.testing.assert_allclose(yaw, [0, 0, 0, 0, 0, c * r * abs(r) * p.length**4 / 32],
                               rtol=1e-13, atol=1e-14)  # fmt: skip
    area = np.pi * p.hull_radius**2
    surge = lhs([2.0, 0, 0, 0, 0, 0])[0]
    assert surge == pytest.approx(0.5 * p.rho * p.cd_axial * area * 4.0, rel=1e-14)
    # the quoted strip bug: 21 strips of L/20 overstate sway by 5 % and yaw by ~21 %
    xs = np.linspace(-0.6, 0.6, 21)
    dx = 1.2 / 20
    assert (21 * dx) / p.length == pytest.approx(1.05)
    assert np.sum(dx * np.abs(xs) ** 3) / (1.2**4 / 32) == pytest.approx(1.21, abs=0.01)


def test_body_lift_closed_form_and_dissipation() -> None:
    """Lift c |u| (v + x_cp r) at the centre of pressure; its power is never negative."""
    p = VehicleParams(damping_linear=(0.0,) * 6, cd_crossflow=0.0, cd_axial=0.0)
    c = 0.5 * p.rho * (2 * p.hull_radius) ** 2 * p.cl_body
    x_cp = p.body_lift_position
    assert x_cp == pytest.approx(-0.15 * p.length)
    u, v, r = 1.5, 0.2, -0.1
    got = np.array(ca.DM(damping_vector(p, ca.DM([u, v, 0, 0, 0, r])))).ravel()
    speed = np.hypot(u, 0.01)  # |u| smoothed over 1 cm/s
    y = c * (speed * v + x_cp * u * r)
    n = c * (x_cp * u * v + x_cp**2 * speed * r)  # = x_cp y for |u| >> 1 cm/s
    np.testing.assert_allclose(got[[1, 5]], [y, n], rtol=1e-12)
    assert n == pytest.approx(x_cp * y, rel=1e-4)
    for _ in range(50):
        nu = RNG.normal(size=6)
        assert nu @ np.array(ca.DM(damping_vector(p, ca.DM(nu)))).ravel() >= -1e-12


def test_coriolis_is_skew_symmetric_for_any_symmetric_mass() -> None:
    for _ in range(20):
        a = RNG.normal(size=(6, 6))
        mass = a @ a.T + 6 * np.eye(6)
        nu = RNG.normal(size=6)
        c = np.array(ca.DM(coriolis_matrix(mass, ca.DM(nu))))
        np.testing.assert_allclose(c + c.T, 0.0, atol=1e-12)
        assert nu @ c @ nu == pytest.approx(0.0, abs=1e-12)


def test_rigid_body_coriolis_closed_form() -> None:
    """CG at the origin: C_RB nu = [m omega x v; omega x (I omega)]."""
    p = VehicleParams()
    mass = np.diag([p.mass] * 3 + [p.Ixx, p.Iyy, p.Izz])
    nu = RNG.normal(size=6)
    v, w = nu[:3], nu[3:]
    got = np.array(ca.DM(coriolis_matrix(mass, ca.DM(nu)) @ ca.DM(nu))).ravel()
    expected = np.concatenate([p.mass * np.cross(w, v), np.cross(w, mass[3:, 3:] @ w)])
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
