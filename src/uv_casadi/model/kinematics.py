"""Attitude kinematics: zyx Euler angles (eqs. 4-6) and unit quaternions.

Every function takes and returns CasADi expressions (``SX``, ``MX`` or
``DM``), so the same code builds the symbolic model and evaluates numbers.

Conventions (Fossen 2021, ch. 2): ``R`` rotates body-frame vectors into NED,
``p_dot = R(Theta) v``; the quaternion is ``q = [eta, eps1, eps2, eps3]``
(scalar first), ``q_dot = T(q) omega``.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "EULER_COS_THETA_MIN",
    "GUESS_PITCH_LIMIT",
    "PLAN_PITCH_LIMIT",
    "TRIM_PITCH_LIMIT",
    "euler_rate_matrix",
    "euler_to_quaternion",
    "quaternion_rate_matrix",
    "rotation_from_euler",
    "rotation_from_quaternion",
    "rotation_matrices",
    "rotation_to_euler",
    "skew",
]

Expr = Any  # casadi SX / MX / DM

# -- the pitch limits, named once -------------------------------------------------
# Euler angles (eq. 6) are singular at theta = +-90 deg.  Each use keeps its own
# margin from it, widest where an optimiser or a root finder explores freely.

EULER_COS_THETA_MIN = 1e-2
"""Euler kinematics are refused where |cos(theta)| falls below this (|theta| >
89.43 deg): by :func:`~uv_casadi.simulate` (a run stops there) and by
:func:`~uv_casadi.analysis.linearize` (no linear model there)."""

PLAN_PITCH_LIMIT = math.radians(85.0)
"""|theta| bound of the planner's Euler-angle transcription (rad); start and target
beyond it are refused."""

GUESS_PITCH_LIMIT = math.radians(60.0)
"""The planner's initial guess climbs or dives at no more than this (rad)."""

TRIM_PITCH_LIMIT = math.radians(80.0)
"""Cruise trim searches the pitch angle within +-this (rad)."""


def _expr(v: Any) -> Expr:
    """CasADi expressions pass through; numbers (numpy, lists) become DM."""
    if isinstance(v, (ca.SX, ca.MX, ca.DM)):
        return v
    return ca.DM(v)


def skew(v: Expr) -> Expr:
    """Skew-symmetric matrix S(v) with S(v) w = v x w, shape (3, 3)."""
    v = _expr(v)
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def rotation_from_euler(phi: Expr, theta: Expr, psi: Expr) -> Expr:
    """Rotation body -> NED, R = Rz(psi) Ry(theta) Rx(phi) (eq. 5, J1).

    The paper's print of eq. 5 swaps phi and theta in four entries
    (docs/theory.md, correction 1); this is Fossen's matrix, orthogonal with det 1.

    Parameters
    ----------
    phi, theta, psi : scalar expressions
        Roll, pitch and yaw (rad).

    Returns
    -------
    (3, 3) expression
    """
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    cth, sth = ca.cos(theta), ca.sin(theta)
    cpsi, spsi = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth),
        ca.horzcat(spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi),
        ca.horzcat(-sth, cth * sphi, cth * cphi),
    )


def euler_rate_matrix(phi: Expr, theta: Expr) -> Expr:
    """Euler-angle rate matrix T(Theta), Theta_dot = T omega (eq. 6, J2).

    Singular at theta = +-pi/2 (the 1/cos(theta) entries), docs/theory.md, correction 2.

    Parameters
    ----------
    phi, theta : scalar expressions
        Roll and pitch (rad).

    Returns
    -------
    (3, 3) expression
    """
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    sec = 1 / ca.cos(theta)
    tth = ca.sin(theta) * sec  # tan(theta), sharing sin and cos with J1
    return ca.vertcat(
        ca.horzcat(1, sphi * tth, cphi * tth),
        ca.horzcat(0, cphi, -sphi),
        ca.horzcat(0, sphi * sec, cphi * sec),
    )


def rotation_from_quaternion(q: Expr) -> Expr:
    """Rotation body -> NED of a unit quaternion, R = I + 2 eta S(eps) + 2 S(eps)^2.

    Parameters
    ----------
    q : 4-vector expression
        ``[eta, eps1, eps2, eps3]``, assumed of unit norm.

    Returns
    -------
    (3, 3) expression
    """
    q = _expr(q)
    eta: Any = q[0]
    eps = q[1:4]
    s = skew(eps)
    return ca.DM(np.eye(3)) + 2 * eta * s + 2 * (s @ s)


def quaternion_rate_matrix(q: Expr) -> Expr:
    """Quaternion rate matrix, q_dot = T(q) omega, shape (4, 3).

    ``T(q) = 1/2 [-eps^T; eta I + S(eps)]`` (Fossen 2021, eq. 2.83).
    """
    q = _expr(q)
    eta = q[0]
    eps = q[1:4]
    return 0.5 * ca.vertcat(-eps.T, eta * ca.DM(np.eye(3)) + skew(eps))


def euler_to_quaternion(phi: Expr, theta: Expr, psi: Expr) -> Expr:
    """Unit quaternion of the zyx Euler angles (rad), ``[eta, eps1, eps2, eps3]``."""
    c1, s1 = ca.cos(phi / 2), ca.sin(phi / 2)
    c2, s2 = ca.cos(theta / 2), ca.sin(theta / 2)
    c3, s3 = ca.cos(psi / 2), ca.sin(psi / 2)
    return ca.vertcat(
        c1 * c2 * c3 + s1 * s2 * s3,
        s1 * c2 * c3 - c1 * s2 * s3,
        c1 * s2 * c3 + s1 * c2 * s3,
        c1 * c2 * s3 - s1 * s2 * c3,
    )


def rotation_to_euler(rot: Expr) -> Expr:
    """zyx Euler angles [phi, theta, psi] (rad) of a rotation matrix.

    ``theta = atan2(-R31, sqrt(R32^2 + R33^2))`` lies in [-pi/2, pi/2];
    ``phi`` and ``psi`` come from ``atan2`` and lie in [-pi, pi].  At
    theta = +-pi/2 the split between phi and psi is not unique; this returns
    one valid split.
    """
    rot = _expr(rot)
    phi = ca.atan2(rot[2, 1], rot[2, 2])
    theta = ca.atan2(-rot[2, 0], ca.sqrt(rot[2, 1] ** 2 + rot[2, 2] ** 2))
    psi = ca.atan2(rot[1, 0], rot[0, 0])
    return ca.vertcat(phi, theta, psi)


def rotation_matrices(angles: np.ndarray) -> np.ndarray:
    """Body -> NED rotations of zyx Euler angles, shape (n, 3, 3) from (n, 3) (rad)."""
    a = np.atleast_2d(np.asarray(angles, dtype=float))
    cf, sf = np.cos(a[:, 0]), np.sin(a[:, 0])
    ct, st = np.cos(a[:, 1]), np.sin(a[:, 1])
    cp, sp = np.cos(a[:, 2]), np.sin(a[:, 2])
    rot = np.empty((a.shape[0], 3, 3))
    rot[:, 0, 0] = cp * ct
    rot[:, 0, 1] = -sp * cf + cp * st * sf
    rot[:, 0, 2] = sp * sf + cp * cf * st
    rot[:, 1, 0] = sp * ct
    rot[:, 1, 1] = cp * cf + sf * st * sp
    rot[:, 1, 2] = -cp * sf + st * sp * cf
    rot[:, 2, 0] = -st
    rot[:, 2, 1] = ct * sf
    rot[:, 2, 2] = ct * cf
    return rot
