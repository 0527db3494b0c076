"""Optimal manoeuvres: the planner's NLP (multiple shooting), its solvers, the Newton corrector."""

from __future__ import annotations

from ..errors import InfeasibleRequestError
from .corrector import CorrectorResult, NewtonCorrector
from .planner import PITCH_LIMIT, PLANNERS, Planner, PlanResult, plan

__all__ = [
    "PITCH_LIMIT",
    "PLANNERS",
    "CorrectorResult",
    "InfeasibleRequestError",
    "NewtonCorrector",
    "PlanResult",
    "Planner",
    "plan",
]
