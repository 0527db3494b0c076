"""Trim: the thrusts and pitch of steady, straight, level cruise.

At cruise the vehicle moves through the water at speed U along a horizontal
straight line with constant attitude (roll 0, pitch theta, any heading): body
velocity ``nu_r = (U cos theta, 0, U sin theta, 0, 0, 0)``, and ``nu_dot = 0``.

The four thrusts act on surge, pitch and yaw only (eq. 15), so the heave
equation fixes the pitch alone: with W = B the trim is level (theta = 0); a
heavy or light vehicle needs the hull's cross-flow lift, so it cruises at the
pitch whose heave drag balances W - B.  Then surge, pitch and yaw are three
linear equations in four thrusts: they fix the thrusts up to one free
combination (f1 - f2 + f3 - f4, which makes no force or moment), and the
minimum-norm solution is taken.  Because the thrusters sit h/2 above the CG
(eq. 15), the lower pair pushes harder than the upper.

Everything is evaluated through the model's own CasADi ``dynamics``, so the
trim holds for whatever terms are switched on.  In the drag-free presets
(``ideal``, ``restoring``) "cruise" is coasting: zero thrust keeps any speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import InputError
from ..model.kinematics import TRIM_PITCH_LIMIT, rotation_matrices
from ..model.vehicle import VehicleModel
from ..validation import check_instance, check_number

__all__ = ["TrimResult", "trim_cruise"]

MAX_SPEED = 100.0
"""The fastest cruise :func:`trim_cruise` looks for (m/s)."""

RESIDUAL_TOL = 1e-8  # max |nu_dot| accepted as steady (m/s^2, rad/s^2)


@dataclass(frozen=True)
class TrimResult:
    """A cruise trim.

    Attributes
    ----------
    speed : float
        Speed through the water U (m/s).
    pitch : float
        Trim pitch theta (rad); also the angle of attack, since the path is level.
    state : numpy.ndarray
        The 12-vector [eta; nu] at trim (at the origin, heading as asked).
    thrust : numpy.ndarray
        Minimum-norm trim thrusts [f1..f4] (N).
    residual : float
        max |nu_dot| at the trim (should be ~0).
    success : bool
    message : str
    """

    speed: float
    pitch: float
    state: np.ndarray
    thrust: np.ndarray
    residual: float
    success: bool
    message: str


def _cruise_state(
    speed: float, pitch: float, heading: float, current_body: np.ndarray
) -> np.ndarray:
    x = np.zeros(12)
    x[4] = pitch
    x[5] = heading
    x[6] = speed * math.cos(pitch)
    x[8] = speed * math.sin(pitch)
    x[6:9] += current_body
    return x


def trim_cruise(model: VehicleModel, speed: float, *, heading: float = 0.0) -> TrimResult:
    """Thrusts (minimum norm) and pitch for steady straight level cruise at ``speed``.

    Parameters
    ----------
    model : VehicleModel
    speed : float
        Speed through the water (m/s), >= 0.
    heading : float, optional
        Yaw (rad); matters only with a current.

    Returns
    -------
    TrimResult
        ``success`` is False, with the reason in ``message``, when no level
        cruise exists (e.g. W != B without damping to make lift), or the
        thrusts found exceed the thruster limits.
    """
    check_instance("model", model, VehicleModel, "from build_model()")
    speed = check_number("speed", speed, unit="m/s", non_negative=True)
    if speed > MAX_SPEED:
        raise InputError(
            "speed",
            f"must be at most {MAX_SPEED:g} m/s (no underwater vehicle cruises faster, and the "
            f"quadratic drag of {speed:g} m/s overflows), got {speed:g}",
        )
    heading = check_number("heading", heading, unit="rad")
    params = model.params
    mass = model.mass_matrix
    t_matrix = model.thrust_matrix
    n_thr = model.n_thrusters

    def current_body(pitch: float) -> np.ndarray:
        if "current" not in model.terms:
            return np.zeros(3)

        rot = rotation_matrices(np.array([[0.0, pitch, heading]]))[0]
        return rot.T @ np.asarray(params.current)

    def generalised_force(pitch: float, thrust: np.ndarray) -> np.ndarray:
        """M nu_dot at the cruise state: T f minus the left-hand-side terms."""
        x = _cruise_state(speed, pitch, heading, current_body(pitch))
        return mass @ model.rhs(_full_state(model, x, thrust), thrust)[_nu_slice(model)]

    zero = np.zeros(n_thr)
    heave = lambda th: generalised_force(th, zero)[2]  # noqa: E731
    lo, hi = -TRIM_PITCH_LIMIT, TRIM_PITCH_LIMIT
    h0, h_lo, h_hi = heave(0.0), heave(lo), heave(hi)
    scale = max(1.0, params.weight)
    if abs(h0) <= 1e-12 * scale:
        pitch = 0.0
    elif h_lo * h_hi < 0:
        pitch = float(brentq(heave, lo, hi, xtol=1e-14, rtol=1e-14, maxiter=200))
    else:
        return TrimResult(
            speed, math.nan, _cruise_state(speed, 0.0, heading, np.zeros(3)), zero,
            abs(h0), False,
            "no level cruise: the heave force (W - B = "
            f"{params.weight - params.buoyancy_force:.4g} N) cannot be balanced by any pitch "
            "up to 80 deg (the thrusters push along x only; without damping there is no lift)",
        )  # fmt: skip
    # the thrusts must supply -(M nu_dot at f = 0) in surge, pitch and yaw: minimum norm
    need = -generalised_force(pitch, zero)
    thrust, *_ = np.linalg.lstsq(t_matrix, need, rcond=None)
    x = _cruise_state(speed, pitch, heading, current_body(pitch))
    nu_dot = model.rhs(_full_state(model, x, thrust), thrust)[_nu_slice(model)]
    residual = float(np.max(np.abs(nu_dot)))
    success = residual <= RESIDUAL_TOL * max(1.0, speed**2)
    message = "trimmed" if success else (
        f"no steady cruise: the residual acceleration is {residual:.3g} "
        "(sway, heave or roll cannot be balanced by the thrusters)"
    )  # fmt: skip
    t_lo, t_hi = params.thrust_bounds
    if np.any(thrust < t_lo - 1e-9) or np.any(thrust > t_hi + 1e-9):
        success = False  # (the residual above is then that of the saturated thrusts)
        message = f"the trim thrusts {np.round(thrust, 3).tolist()} N exceed the thruster limits"
    return TrimResult(speed, pitch, x, thrust, residual, success, message)


def _full_state(model: VehicleModel, euler_state: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """The model's state; with a thruster lag, the actual thrusts at their steady value."""
    x = model.model_state(euler_state)
    n_pose = 12 if model.kinematics == "euler" else 13
    if x.size > n_pose:
        x[n_pose:] = thrust
    return x


def _nu_slice(model: VehicleModel) -> slice:
    n_pose = 12 if model.kinematics == "euler" else 13
    return slice(n_pose - 6, n_pose)
