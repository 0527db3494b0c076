"""The planning problem: the vehicle, the options, and the limits they make together.

A :class:`PlanProblem` is *what* is planned (as python-control's
``OptimalControlProblem`` or rockit's ``Ocp``); *how* it becomes an NLP is
the transcription's job (:mod:`uv_casadi.ocp.transcription`).

The planner works in the 12-state Euler form of the model,
``model.with_kinematics("euler")``, with |theta| kept below
:data:`PITCH_LIMIT`, where eq. 6 is well conditioned; the plan's thrusts
re-simulate in any kinematics.  The thrust limits are the planner's own
(``thrust_min``/``thrust_max``) intersected with the vehicle's saturation
(``VehicleParams.thrust_bounds``), so a plan never commands more than the
thrusters give.  Since the plan keeps within them, the saturation inside
the model's dynamics would only ever act at the bound, where it has no
derivative (an interior-point solver relaxes its bounds by 1e-8 and stalls
on the kink): for a vehicle with bounded thrusters the dynamics are taken
from the same model without the saturation.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cached_property

import numpy as np

from ..errors import InputError
from ..model.kinematics import PLAN_PITCH_LIMIT
from ..model.vehicle import VehicleModel, build_model
from ..validation import check_instance
from .options import PlanOptions

__all__ = ["PITCH_LIMIT", "PlanProblem"]

PITCH_LIMIT = PLAN_PITCH_LIMIT
"""|theta| bound (rad) of the planner's Euler-angle transcription (from the kinematics module)."""


class PlanProblem:
    """A vehicle and a planner's options, checked against each other.

    Parameters
    ----------
    model : VehicleModel
        The vehicle, in any kinematics; no thruster lag (the planner
        transcribes the 12 states [eta; nu]).
    options : PlanOptions

    Raises
    ------
    InputError
        When the model is not a :class:`VehicleModel`, has a thruster lag,
        or the thrust limits do not fit its thrusters.
    """

    def __init__(self, model: VehicleModel, options: PlanOptions) -> None:
        check_instance("model", model, VehicleModel, "build one with build_model")
        check_instance("options", options, PlanOptions)
        if model.params.thruster_time_constant > 0:
            raise InputError(
                "model",
                "must have no thruster lag (the planner transcribes the 12 states [eta; nu]), "
                f"got thruster_time_constant = {model.params.thruster_time_constant:g} s",
            )
        lo, hi = options.thrust_limits(model.params)
        lo.setflags(write=False)
        hi.setflags(write=False)
        self._model = model
        self._options = options
        self._thrust_min = lo
        self._thrust_max = hi

    @property
    def model(self) -> VehicleModel:
        """The vehicle as given (its kinematics re-simulate the plans)."""
        return self._model

    @property
    def options(self) -> PlanOptions:
        """The planner's options."""
        return self._options

    @property
    def euler_model(self) -> VehicleModel:
        """The vehicle's Euler-angle form, ``model.with_kinematics("euler")``."""
        return self._model.with_kinematics("euler")

    @cached_property
    def dynamics_model(self) -> VehicleModel:
        """The Euler-angle model whose dynamics the NLP integrates.

        :attr:`euler_model` itself when the thrusters are unbounded;
        otherwise the same vehicle without the saturation (the plan keeps
        within :attr:`thrust_min` and :attr:`thrust_max`, which lie inside
        it, so the two agree wherever the plan goes).
        """
        euler = self.euler_model
        lo, hi = euler.params.thrust_bounds
        if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
            return euler
        free = replace(euler.params, thrust_min=None, thrust_max=None)
        return build_model(free, terms=list(euler.terms), kinematics="euler")

    @property
    def thrust_min(self) -> np.ndarray:
        """Lower thrust bound of each thruster (N), shape (n_thrusters,), read-only."""
        return self._thrust_min

    @property
    def thrust_max(self) -> np.ndarray:
        """Upper thrust bound of each thruster (N), shape (n_thrusters,), read-only."""
        return self._thrust_max

    @property
    def n_thrusters(self) -> int:
        """Number of thrusters."""
        return self._model.n_thrusters

    @property
    def hull_clearance(self) -> float:
        """Distance (m) kept between the centre line and an obstacle: hull radius + clearance."""
        return float(self._model.params.hull_radius + self._options.clearance)

    @property
    def reversible(self) -> bool:
        """Every thruster can push both ways (its bounds straddle zero)."""
        return bool(np.all(self._thrust_min < 0))
