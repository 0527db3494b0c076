"""Rotation matrices and attitude kinematics (eqs. 4-6, docs/theory.md, corrections 1-2)."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import pytest

from uv_casadi.model.kinematics import (
    euler_rate_matrix,
    euler_to_quaternion,
    quaternion_rate_matrix,
    rotation_from_euler,
    rotation_from_quaternion,
    rotation_to_euler,
    skew,
)

TIGHT = 1e-13  # closed-form matrices of unit entries, to rounding
ENTRY = 1e-15  # one entry of R against its printed formula
UNIT = 1e-14  # norms and products of unit quaternions
ANGLE_BACK = 1e-12  # angles back from R (atan2 of rounded entries)
FD_STEP = 1e-6  # central differences of R along the rate
FD_RTOL, FD_ATOL = 1e-7, 1e-8  # their truncation error, O(h^2), and rounding, O(eps / h)
RNG = np.random.default_rng(7)
ANGLES = [
    (RNG.uniform(-np.pi, np.pi), RNG.uniform(-1.5, 1.5), RNG.uniform(-np.pi, np.pi))
    for _ in range(20)
]


def num(x: Any) -> np.ndarray:
    """A CasADi value (DM, or numbers the kinematics turned into one) as a numpy array."""
    return np.array(ca.DM(x))


def rx(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def ry(a: float) -> np.ndarray:
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def rz(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


@pytest.mark.parametrize("angles", ANGLES)
def test_rotation_is_zyx_product_orthogonal_det1(angles: tuple[float, float, float]) -> None:
    phi, theta, psi = angles
    rot = num(rotation_from_euler(phi, theta, psi))
    np.testing.assert_allclose(rot, rz(psi) @ ry(theta) @ rx(phi), rtol=TIGHT, atol=TIGHT)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), rtol=TIGHT, atol=TIGHT)
    assert np.linalg.det(rot) == pytest.approx(1.0, rel=TIGHT, abs=TIGHT)


def test_errata_entries() -> None:
    """docs/theory.md, correction 1, the entries the paper's eq. 5 prints wrong."""
    phi, theta, psi = 0.3, -0.7, 1.9
    c, s = np.cos, np.sin
    rot = num(rotation_from_euler(phi, theta, psi))
    assert rot[0, 1] == pytest.approx(
        -s(psi) * c(phi) + c(psi) * s(theta) * s(phi), rel=0, abs=ENTRY
    )
    assert rot[0, 2] == pytest.approx(
        s(psi) * s(phi) + c(psi) * c(phi) * s(theta), rel=0, abs=ENTRY
    )
    assert rot[1, 1] == pytest.approx(
        c(psi) * c(phi) + s(phi) * s(theta) * s(psi), rel=0, abs=ENTRY
    )
    assert rot[1, 2] == pytest.approx(
        -c(psi) * s(phi) + s(theta) * s(psi) * c(phi), rel=0, abs=ENTRY
    )


@pytest.mark.parametrize("angles", ANGLES)
def test_quaternion_matches_euler(angles: tuple[float, float, float]) -> None:
    q = num(euler_to_quaternion(*angles)).ravel()
    assert np.linalg.norm(q) == pytest.approx(1.0, rel=UNIT, abs=UNIT)
    rq = num(rotation_from_quaternion(q))
    np.testing.assert_allclose(rq, num(rotation_from_euler(*angles)), rtol=TIGHT, atol=TIGHT)
    np.testing.assert_allclose(rq.T @ rq, np.eye(3), rtol=TIGHT, atol=TIGHT)
    back = num(rotation_to_euler(rq)).ravel()
    np.testing.assert_allclose(back, angles, rtol=ANGLE_BACK, atol=ANGLE_BACK)


@pytest.mark.parametrize("angles", ANGLES[:8])
def test_rate_matrices_give_rdot_equal_r_skew_omega(angles: tuple[float, float, float]) -> None:
    """d/dt R = R S(omega) for both eq. 6 and the quaternion rate matrix."""
    omega = RNG.normal(size=3)
    rot = num(rotation_from_euler(*angles))
    expected = rot @ num(skew(omega))
    h = FD_STEP
    ang = np.array(angles)
    rate = num(euler_rate_matrix(ang[0], ang[1])) @ omega
    deriv = (
        num(rotation_from_euler(*(ang + h * rate))) - num(rotation_from_euler(*(ang - h * rate)))
    ) / (2 * h)
    np.testing.assert_allclose(deriv, expected, rtol=FD_RTOL, atol=FD_ATOL)
    q = num(euler_to_quaternion(*angles)).ravel()
    qdot = num(quaternion_rate_matrix(q)) @ omega
    assert q @ qdot == pytest.approx(0.0, rel=0, abs=UNIT)  # keeps the unit norm
    deriv_q = (
        num(rotation_from_quaternion(q + h * qdot)) - num(rotation_from_quaternion(q - h * qdot))
    ) / (2 * h)
    np.testing.assert_allclose(deriv_q, expected, rtol=FD_RTOL, atol=FD_ATOL)


def test_euler_rate_matrix_is_singular_at_90_degrees() -> None:
    t_near = num(euler_rate_matrix(0.1, np.pi / 2 - 1e-9))
    assert np.max(np.abs(t_near)) > 1e7
