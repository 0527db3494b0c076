"""Simulation: integrators (Butcher tableaus), the compiled rollout, :func:`simulate`, results."""

from __future__ import annotations

from .batch import BatchResult, simulate_batch
from .integrators import (
    EULER,
    METHODS,
    MIDPOINT,
    RK4,
    ROLLOUTS,
    ButcherTableau,
    Rollout,
    RolloutResult,
    make_rollout,
    make_step,
)
from .results import STATE_NAMES, Trajectory, wrap_angle
from .runner import PAPER_CASES, read_thrust_file, simulate, simulate_chunks, steps_for

__all__ = [
    "EULER",
    "METHODS",
    "MIDPOINT",
    "PAPER_CASES",
    "RK4",
    "ROLLOUTS",
    "STATE_NAMES",
    "BatchResult",
    "ButcherTableau",
    "Rollout",
    "RolloutResult",
    "Trajectory",
    "make_rollout",
    "make_step",
    "read_thrust_file",
    "simulate",
    "simulate_batch",
    "simulate_chunks",
    "steps_for",
    "wrap_angle",
]
