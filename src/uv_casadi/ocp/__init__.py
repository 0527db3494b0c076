"""Optimal manoeuvres: thrust profiles that take the vehicle to a target pose.

Direct multiple shooting over the model's RK4 step, solved with IPOPT
(default) or FATROP, re-solvable for new targets, new vehicles of the same
structure and new currents (the vehicle's numbers ``p`` are parameters of
the NLP, :meth:`Planner.solve`'s ``params=`` and ``current=``), and
warm-started by a Newton corrector.  One job per module, imports one way
(top to bottom):

- :mod:`~uv_casadi.ocp.options`: :class:`PlanOptions`, the planner's options, validated once;
- :mod:`~uv_casadi.ocp.request`: :class:`PlanRequest`, a solve's start state ``x0``,
  target, obstacles and waypoints, checked;
- :mod:`~uv_casadi.ocp.problem`: :class:`PlanProblem`, the vehicle with the options
  (the Euler-angle model, the thrust limits: the planner's and the vehicle's), and
  the same for the vehicle of a solve (:meth:`PlanProblem.for_vehicle`);
- :mod:`~uv_casadi.ocp.result`: :class:`PlanResult` and its public :class:`PlanSolution`;
- :mod:`~uv_casadi.ocp.transcription`: :class:`Transcription`, the multiple-shooting NLP,
  and its :class:`Layout`;
- :mod:`~uv_casadi.ocp.feasibility`: the refusals before solving
  (:class:`~uv_casadi.errors.InfeasibleRequestError`, with the reason);
- :mod:`~uv_casadi.ocp.guess`: the initial guess and the shifted warm start;
- :mod:`~uv_casadi.ocp.corrector`: the Newton corrector of warm re-solves;
- :mod:`~uv_casadi.ocp.solvers`: :class:`NlpSolvers`, IPOPT/FATROP, compiled or not,
  and the status text;
- :mod:`~uv_casadi.ocp.planner`: :class:`Planner`, which puts them together, and
  :func:`plan`, with its bounded cache :data:`PLANNERS`.
"""

from __future__ import annotations

from ..errors import InfeasibleRequestError
from .corrector import CorrectorResult, NewtonCorrector, NotBandedError
from .options import PlanOptions
from .planner import PLANNERS, Planner, plan, planner_for
from .problem import PITCH_LIMIT, PlanProblem
from .request import PlanRequest
from .result import PlanResult, PlanSolution
from .solvers import NlpSolvers
from .transcription import Layout, Transcription

__all__ = [
    "PITCH_LIMIT",
    "PLANNERS",
    "CorrectorResult",
    "InfeasibleRequestError",
    "Layout",
    "NewtonCorrector",
    "NlpSolvers",
    "NotBandedError",
    "PlanOptions",
    "PlanProblem",
    "PlanRequest",
    "PlanResult",
    "PlanSolution",
    "Planner",
    "Transcription",
    "plan",
    "planner_for",
]
