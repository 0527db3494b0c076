"""Where the solver starts: a kinematic initial guess, or a previous plan moved over.

:func:`initial_guess` draws a path a vehicle could follow (turn towards the
target, go, turn to its attitude), pushed sideways around the obstacles
(:func:`detour`); :func:`shifted_guess` moves a previous solution's states
smoothly to a new start and target, for a warm start.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.kinematics import GUESS_PITCH_LIMIT, rotation_matrices
from ..simulation.results import wrap_angle
from .problem import PlanProblem
from .result import PlanSolution
from .transcription import Layout

__all__ = ["detour", "initial_guess", "shifted_guess"]


def _wrap(angle: float) -> float:
    """One angle (rad) wrapped to (-pi, pi] (``wrap_angle`` works on arrays)."""
    return float(wrap_angle(np.array([angle]))[0])


def initial_guess(
    problem: PlanProblem,
    layout: Layout,
    x0: np.ndarray,
    target: np.ndarray,
    obstacles: np.ndarray | None = None,
) -> np.ndarray:
    """A kinematically sensible path: turn towards the target, go, turn to its attitude.

    Positions move along the straight line with a smooth (cubic) speed
    profile, pushed around the obstacles; the heading first turns to the
    line's bearing (or its reverse, when going backwards is the shorter
    turn and thrust is reversible), holds it, then turns to the target
    heading; pitch does the same with the line's elevation, capped at
    :data:`~uv_casadi.model.kinematics.GUESS_PITCH_LIMIT`.  Body velocities
    follow from the path; thrusts start at zero (or, one-way, at 5 % of
    their range).

    Parameters
    ----------
    problem : PlanProblem
    layout : Layout
        The decision vector's layout.
    x0 : numpy.ndarray, shape (12,)
        Start state (m, rad, m/s, rad/s).
    target : numpy.ndarray, shape (6,)
        Target pose (m, rad).
    obstacles : numpy.ndarray, shape (k, 4), optional
        Sphere centres and radii (m).

    Returns
    -------
    numpy.ndarray, shape (n_w,)
        The decision vector.
    """
    N = layout.intervals
    T = layout.t_final
    f_min, f_max = problem.thrust_min, problem.thrust_max
    s = np.linspace(0.0, 1.0, N + 1)
    blend = 3 * s**2 - 2 * s**3  # smooth start and stop
    dblend = (6 * s - 6 * s**2) / T
    d = target[0:3] - x0[0:3]
    dist = float(np.linalg.norm(d))
    pos = x0[0:3][None, :] + blend[:, None] * d[None, :]
    pos = detour(pos, d, obstacles, problem.hull_clearance)
    vel = np.gradient(pos, T / N, axis=0)
    vel[0] = dblend[0] * d
    psi0, psi1 = float(x0[5]), float(target[5])
    th0, th1 = float(x0[4]), float(target[4])
    if dist > 1e-9:
        bearing = math.atan2(d[1], d[0])
        elevation = -math.atan2(d[2], math.hypot(d[0], d[1]))
        reverse = problem.reversible and abs(_wrap(bearing + math.pi - psi0)) < abs(
            _wrap(bearing - psi0)
        )
        if reverse:
            bearing += math.pi
            elevation = -elevation
        horizontal = math.hypot(d[0], d[1]) > 1e-9
        psi_mid = psi0 + _wrap(bearing - psi0) if horizontal else psi0
        th_mid = float(np.clip(elevation, -GUESS_PITCH_LIMIT, GUESS_PITCH_LIMIT))
    else:
        psi_mid, th_mid = psi0, th0
    psi1 = psi_mid + _wrap(psi1 - psi_mid)

    def phases(a0: float, a_mid: float, a1: float) -> np.ndarray:
        out = np.empty_like(s)
        first, last = s < 0.2, s > 0.8
        out[first] = a0 + (a_mid - a0) * (3 * (s[first] / 0.2) ** 2 - 2 * (s[first] / 0.2) ** 3)
        out[~first & ~last] = a_mid
        r = (s[last] - 0.8) / 0.2
        out[last] = a_mid + (a1 - a_mid) * (3 * r**2 - 2 * r**3)
        return out

    psi = phases(psi0, psi_mid, psi1)
    theta = phases(th0, th_mid, th1)
    phi = x0[3] + s * (target[3] - x0[3])
    x = np.zeros((12, N + 1))
    x[0:3] = pos.T
    x[3], x[4], x[5] = phi, theta, psi

    rot = rotation_matrices(np.column_stack([phi, theta, psi]))
    body = np.einsum("nji,nj->ni", rot, vel)
    x[6] = body[:, 0]  # the vehicle moves along its axis: v, w are left to the solver
    x[10] = np.gradient(theta, T / N)
    x[11] = np.gradient(psi, T / N)
    x[:, 0] = x0
    # thrusts: zero, moved inside the bounds (a one-way thruster starts at 5 % of its range)
    f_guess = np.clip(0.0, f_min + 0.05 * (f_max - f_min), f_max - 0.05 * (f_max - f_min))
    f_guess = np.where((f_min < 0) & (f_max > 0), 0.0, f_guess)
    return layout.pack(x.T, np.tile(f_guess, (N, 1)), T)


def detour(pos: np.ndarray, d: np.ndarray, obstacles: np.ndarray | None, hull: float) -> np.ndarray:
    """Push guessed points out of the obstacles, sideways to the straight line.

    Parameters
    ----------
    pos : numpy.ndarray, shape (N + 1, 3)
        Points on the straight line (m).
    d : numpy.ndarray, shape (3,)
        The line's direction (target minus start, m).
    obstacles : numpy.ndarray, shape (k, 4) or None
        Sphere centres and radii (m).
    hull : float
        Hull radius plus clearance (m); points are pushed 0.5 m beyond it.

    Returns
    -------
    numpy.ndarray, shape (N + 1, 3)
    """
    if obstacles is None or obstacles.size == 0:
        return pos
    out = pos.copy()
    line = d / (np.linalg.norm(d) or 1.0)
    side = np.cross(line, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-9:
        side = np.array([0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    for ob in obstacles.reshape(-1, 4):
        c, rad = ob[:3], ob[3] + hull + 0.5
        rel = out - c
        radial = rel - np.outer(rel @ line, line)  # away from the centre, across the line
        dist_line = np.linalg.norm(rel - np.outer(rel @ line, line), axis=1)
        inside = np.linalg.norm(rel, axis=1) < rad
        for k in np.nonzero(inside)[0]:
            direction = radial[k] / dist_line[k] if dist_line[k] > 1e-6 else side
            along = rel[k] @ line
            needed = math.sqrt(max(rad**2 - along**2, 0.0))
            out[k] = c + along * line + needed * direction
    return out


def shifted_guess(
    layout: Layout,
    previous: PlanSolution,
    x0: np.ndarray,
    target: np.ndarray,
    thrust_min: np.ndarray | None = None,
    thrust_max: np.ndarray | None = None,
) -> np.ndarray:
    """A previous solution, its states moved smoothly to a new start and target.

    Parameters
    ----------
    layout : Layout
        The layout of both the previous and the new decision vector.
    previous : PlanSolution
    x0 : numpy.ndarray, shape (12,)
        The new start state.
    target : numpy.ndarray, shape (6,)
        The new target pose.
    thrust_min, thrust_max : numpy.ndarray, shape (n_thrusters,), optional
        The new solve's thrust bounds (N), when they may differ from the
        previous one's (another vehicle): the thrusts are clipped into them.

    Returns
    -------
    numpy.ndarray, shape (n_w,)
        The previous decision vector with the start offset fading out and
        the target offset fading in (cubic blend); thrusts (within the new
        bounds) and T unchanged.
    """
    X, U, T = layout.unpack(np.array(previous.x))
    if thrust_min is not None or thrust_max is not None:
        U = np.clip(U, thrust_min, thrust_max)
    N = layout.intervals
    old_start, old_target = X[0].copy(), previous.target
    s = np.linspace(0.0, 1.0, N + 1)[:, None]
    blend = 3 * s**2 - 2 * s**3
    X[:, :6] += (1 - blend) * (x0[:6] - old_start[:6]) + blend * (target - old_target)
    X[:, 6:] += (1 - blend) * (x0[6:] - old_start[6:])
    return layout.pack(X, U, T)
