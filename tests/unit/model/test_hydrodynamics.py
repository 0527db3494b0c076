"""Hydrodynamic estimates: Lamb's k-factors, the hull strip rule, C(nu)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from uv_casadi import VehicleParams
from uv_casadi.model import coriolis_matrix, damping_vector
from uv_casadi.model.hydrodynamics import hull_strips, lamb_k_factors, spheroid_added_mass

PUBLISHED = 5e-6  # the REMUS 100 k-factors are published to 4-5 figures
PUBLISHED_E = 5e-7  # and the eccentricity to 6
LIMIT = 2e-3  # a spheroid of aspect 1.001 is a sphere to this
NEEDLE = 1e-4  # one of aspect 1000 a needle to this
ROUNDING = 1e-14  # one closed form by two groupings of the same products
ROUNDING_SUM = 1e-13  # a sum of strips against its exact integral
STRIP_ERROR = 0.01  # the quoted strip rule's yaw overstatement, printed as "~21 %"
LIFT_SMOOTHING = 1e-4  # |u| smoothed over 1 cm/s: N = x_cp Y to this at u = 1.5 m/s
SKEW = 1e-12  # C + C^T = 0 for random data, to rounding
CLOSED_FORM = 1e-12  # a force against its closed form, to rounding
SYMMETRY = 1e-15  # strips placed symmetrically: the first moment vanishes to rounding
RNG = np.random.default_rng(11)


def test_remus_100_k_factors() -> None:
    """Published values for the REMUS 100 hull as a prolate spheroid (L 1.6 m, D 0.19 m)."""
    e, k1, k2, kp = lamb_k_factors(1.6, 0.19)
    assert e == pytest.approx(0.992924, rel=0, abs=PUBLISHED_E)
    assert k1 == pytest.approx(0.02704, rel=0, abs=PUBLISHED)
    assert k2 == pytest.approx(0.94870, rel=0, abs=PUBLISHED)
    assert kp == pytest.approx(0.85065, rel=0, abs=PUBLISHED)


def test_k_factors_limits() -> None:
    """A near-sphere tends to k1 = k2 = 1/2, k' = 0; a needle to k1 = 0, k2 = 1."""
    _, k1, k2, kp = lamb_k_factors(1.0, 0.999)
    assert k1 == pytest.approx(0.5, rel=0, abs=LIMIT) and k2 == pytest.approx(0.5, rel=0, abs=LIMIT)
    assert kp == pytest.approx(0.0, rel=0, abs=LIMIT)
    _, k1, k2, _ = lamb_k_factors(1.0, 0.001)
    assert k1 < NEEDLE and k2 == pytest.approx(1.0, rel=0, abs=NEEDLE)


def test_spheroid_added_mass_of_the_paper_hull() -> None:
    a = spheroid_added_mass(1.2, 0.2, 1025.0)
    m_s = 4 / 3 * np.pi * 1025 * 0.6 * 0.1**2
    _, k1, k2, kp = lamb_k_factors(1.2, 0.2)
    np.testing.assert_allclose(a[:3], [k1 * m_s, k2 * m_s, k2 * m_s], rtol=ROUNDING, atol=0)
    i_s = 4 / 15 * np.pi * 1025 * 0.6 * 0.1**2 * (0.6**2 + 0.1**2)
    assert a[3] == 0.0 and a[4] == a[5] == pytest.approx(kp * i_s, rel=ROUNDING, abs=0)
    assert VehicleParams().added_mass_diagonal == pytest.approx(a, rel=ROUNDING, abs=0)


@pytest.mark.parametrize("n", [1, 2, 4, 8])
def test_strip_rule_spans_the_hull_exactly(n: int) -> None:
    x, w = hull_strips(1.2, n)
    assert np.all(np.abs(x) <= 0.6)
    assert w.sum() == pytest.approx(1.2, rel=ROUNDING, abs=0)
    assert (w * x).sum() == pytest.approx(0.0, rel=0, abs=SYMMETRY)
    if n >= 2:  # |x|^3 is a cubic on each half: exact
        assert (w * np.abs(x) ** 3).sum() == pytest.approx(1.2**4 / 32, rel=ROUNDING_SUM, abs=0)


def test_crossflow_drag_closed_forms() -> None:
    """Pure sway: Y = c L v|v|; pure yaw: N = c r|r| L^4/32 (c = rho Cd D / 2)."""
    p = VehicleParams(damping_linear=(0.0,) * 6, cl_body=0.0)
    c = 0.5 * p.rho * p.cd_crossflow * 2 * p.hull_radius
    v, r = 0.7, -0.9

    def lhs(nu: list[float]) -> np.ndarray:
        return np.array(ca.DM(damping_vector(p, ca.DM(nu)))).ravel()

    np.testing.assert_allclose(lhs([0, v, 0, 0, 0, 0]), [0, c * p.length * v * abs(v), 0, 0, 0, 0],
                               rtol=ROUNDING_SUM, atol=ROUNDING)  # fmt: skip
    yaw = lhs([0, 0, 0, 0, 0, r])
    np.testing.assert_allclose(yaw, [0, 0, 0, 0, 0, c * r * abs(r) * p.length**4 / 32],
                               rtol=ROUNDING_SUM, atol=ROUNDING)  # fmt: skip
    area = np.pi * p.hull_radius**2
    surge = lhs([2.0, 0, 0, 0, 0, 0])[0]
    assert surge == pytest.approx(0.5 * p.rho * p.cd_axial * area * 4.0, rel=ROUNDING, abs=0)
    # the quoted strip bug: 21 strips of L/20 overstate sway by 5 % and yaw by ~21 %
    xs = np.linspace(-0.6, 0.6, 21)
    dx = 1.2 / 20
    assert (21 * dx) / p.length == pytest.approx(1.05, rel=ROUNDING, abs=ROUNDING)
    assert np.sum(dx * np.abs(xs) ** 3) / (1.2**4 / 32) == pytest.approx(
        1.21, rel=0, abs=STRIP_ERROR
    )


def test_body_lift_closed_form_and_dissipation() -> None:
    """Lift c |u| (v + x_cp r) at the centre of pressure; its power is never negative."""
    p = VehicleParams(damping_linear=(0.0,) * 6, cd_crossflow=0.0, cd_axial=0.0)
    c = 0.5 * p.rho * (2 * p.hull_radius) ** 2 * p.cl_body
    x_cp = p.body_lift_position
    assert x_cp == pytest.approx(-0.15 * p.length, rel=ROUNDING, abs=ROUNDING)
    u, v, r = 1.5, 0.2, -0.1
    got = np.array(ca.DM(damping_vector(p, ca.DM([u, v, 0, 0, 0, r])))).ravel()
    speed = np.hypot(u, 0.01)  # |u| smoothed over 1 cm/s
    y = c * (speed * v + x_cp * u * r)
    n = c * (x_cp * u * v + x_cp**2 * speed * r)  # = x_cp y for |u| >> 1 cm/s
    np.testing.assert_allclose(got[[1, 5]], [y, n], rtol=CLOSED_FORM, atol=0)
    assert n == pytest.approx(x_cp * y, rel=LIFT_SMOOTHING, abs=0)
    for _ in range(50):
        nu = RNG.normal(size=6)
        assert nu @ np.array(ca.DM(damping_vector(p, ca.DM(nu)))).ravel() >= -CLOSED_FORM


def test_coriolis_is_skew_symmetric_for_any_symmetric_mass() -> None:
    for _ in range(20):
        a = RNG.normal(size=(6, 6))
        mass = a @ a.T + 6 * np.eye(6)
        nu = RNG.normal(size=6)
        c = np.array(ca.DM(coriolis_matrix(mass, ca.DM(nu))))
        np.testing.assert_allclose(c + c.T, 0.0, rtol=0, atol=SKEW)
        assert nu @ c @ nu == pytest.approx(0.0, rel=0, abs=SKEW)


def test_rigid_body_coriolis_closed_form() -> None:
    """CG at the origin: C_RB nu = [m omega x v; omega x (I omega)]."""
    p = VehicleParams()
    mass = np.diag([p.mass] * 3 + [p.Ixx, p.Iyy, p.Izz])
    nu = RNG.normal(size=6)
    v, w = nu[:3], nu[3:]
    got = np.array(ca.DM(coriolis_matrix(mass, ca.DM(nu)) @ ca.DM(nu))).ravel()
    expected = np.concatenate([p.mass * np.cross(w, v), np.cross(w, mass[3:, 3:] @ w)])
    np.testing.assert_allclose(got, expected, rtol=CLOSED_FORM, atol=CLOSED_FORM)
