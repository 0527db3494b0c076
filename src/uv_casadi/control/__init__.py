"""Feedback control of the vehicle: NMPC, a time-varying LQR baseline, and the closed loop.

:mod:`~uv_casadi.control.reference` (what to aim at: a pose to hold, a plan to
track then hold) -> :mod:`~uv_casadi.control.mpc` (:class:`NonlinearMPC`,
Gauss-Newton SQP on the planner's multiple-shooting model, real-time
iteration or full re-solves) and :mod:`~uv_casadi.control.lqr`
(:class:`TrackingLQR`, the cheap baseline) -> :mod:`~uv_casadi.control.loop`
(:func:`closed_loop`: plant, sensors, estimator and controller together).
"""

from __future__ import annotations

from .figures import plot_control
from .loop import (
    KNOWN_START_STD,
    LEARNT_CURRENT_NOISE,
    LEARNT_MODEL_ERROR,
    MISMATCH_MODEL_ERROR,
    MISMATCH_MODEL_ERROR_TIME,
    MISMATCH_PROCESS_NOISE,
    Controller,
    ControlResult,
    attitude_error,
    closed_loop,
    current_threshold_for,
    default_estimator,
    mismatch_params,
)
from .lqr import TrackingLQR
from .mpc import ACROSS_SPREAD, DEFAULT_WEIGHTS, MpcOptions, MpcStep, NonlinearMPC
from .reference import (
    DEFAULT_CURRENT_THRESHOLD,
    DEFAULT_TURN_RATE,
    LEARNT_CURRENT_THRESHOLD,
    Reference,
    allowed_pose,
    heading_into_current,
    unwrap_near,
)
from .scenarios import Mismatch, draw_plant

__all__ = [
    "ACROSS_SPREAD",
    "DEFAULT_CURRENT_THRESHOLD",
    "DEFAULT_TURN_RATE",
    "DEFAULT_WEIGHTS",
    "KNOWN_START_STD",
    "LEARNT_CURRENT_NOISE",
    "LEARNT_CURRENT_THRESHOLD",
    "LEARNT_MODEL_ERROR",
    "MISMATCH_MODEL_ERROR",
    "MISMATCH_MODEL_ERROR_TIME",
    "MISMATCH_PROCESS_NOISE",
    "ControlResult",
    "Controller",
    "Mismatch",
    "MpcOptions",
    "MpcStep",
    "NonlinearMPC",
    "Reference",
    "TrackingLQR",
    "allowed_pose",
    "attitude_error",
    "closed_loop",
    "current_threshold_for",
    "default_estimator",
    "draw_plant",
    "heading_into_current",
    "mismatch_params",
    "plot_control",
    "unwrap_near",
]
