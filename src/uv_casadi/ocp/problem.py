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
on the kink): the dynamics are taken from the same model without the
saturation (:attr:`PlanProblem.dynamics_model`).

The vehicle's numbers are a run-time input (:meth:`VehicleParams.to_vector`,
the vector ``p``): one problem structure (:attr:`PlanProblem.structure`, the
model's without the saturation) serves every vehicle of that structure, and
:meth:`PlanProblem.for_vehicle` is the same problem for another vehicle or
another current.  The thrust bounds of ``p`` (finite or not) are numbers of
the solve, not structure, for the planner: its dynamics have no saturation
either way.
"""

from __future__ import annotations

import dataclasses
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import InputError
from ..model.kinematics import PLAN_PITCH_LIMIT
from ..model.numbers import ModelStructure
from ..model.params import VehicleParams
from ..model.vehicle import VehicleModel, build_model, structure_of
from ..validation import check_instance, check_vector
from .options import PlanOptions

__all__ = ["PITCH_LIMIT", "PlanProblem"]

PITCH_LIMIT = PLAN_PITCH_LIMIT
"""|theta| bound (rad) of the planner's Euler-angle transcription (from the kinematics module)."""


def _nlp_structure(params: VehicleParams, terms: tuple[str, ...]) -> ModelStructure:
    """The structure of the planner's dynamics for a vehicle: Euler angles, no saturation."""
    return dataclasses.replace(structure_of(params, terms, "euler"), saturation=False)


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


class PlanProblem:
    """A vehicle and a planner's options, checked against each other.

    Parameters
    ----------
    model : VehicleModel
        The vehicle, in any kinematics; no thruster lag (the planner
        transcribes the 12 states [eta; nu]).  Its terms and structure are
        the problem's.
    options : PlanOptions
    params : VehicleParams, optional
        The vehicle of this problem when it is not ``model.params``: another
        vehicle of the model's structure (the thrust bounds may differ, finite
        or not).  :meth:`for_vehicle` makes such a problem from a
        :class:`VehicleParams`, a parameter vector or a current.

    Raises
    ------
    InputError
        When the model is not a :class:`VehicleModel`, the vehicle has a
        thruster lag or another structure, or the thrust limits do not fit
        its thrusters (named ``model``, or ``params`` when given).
    """

    def __init__(
        self, model: VehicleModel, options: PlanOptions, params: VehicleParams | None = None
    ) -> None:
        check_instance("model", model, VehicleModel, "build one with build_model")
        check_instance("options", options, PlanOptions)
        name = "model" if params is None else "params"
        if params is None:
            params = model.params
        else:
            check_instance("params", params, VehicleParams, "or a parameter vector p")
        if params.thruster_time_constant > 0:
            raise InputError(
                name,
                "must have no thruster lag (the planner transcribes the 12 states [eta; nu]), "
                f"got thruster_time_constant = {params.thruster_time_constant:g} s",
            )
        self._model = model
        self._options = options
        self._params = params
        if params is not model.params:
            self._check_structure(params)
        try:
            lo, hi = options.thrust_limits(params)
        except InputError as exc:
            if name == "model":
                raise
            raise InputError("params", f"has thrust bounds that make {exc}") from None
        self._thrust_min = _read_only(lo)
        self._thrust_max = _read_only(hi)

    def _check_structure(self, params: VehicleParams) -> None:
        """Refuse a vehicle whose NLP would be another (saturation aside: no clip is planned)."""
        mine = _nlp_structure(self._model.params, self._model.terms)
        theirs = _nlp_structure(params, self._model.terms)
        if theirs != mine:
            diffs = [
                f"{f.name} {getattr(theirs, f.name)!r}, not {getattr(mine, f.name)!r}"
                for f in dataclasses.fields(mine)
                if getattr(theirs, f.name) != getattr(mine, f.name)
            ]
            raise InputError(
                "params",
                f"is a vehicle of another structure than the planner's ({'; '.join(diffs)}): "
                "its NLP is another one, so build a planner for it",
            )

    # -- the vehicle of a solve ---------------------------------------------------
    def for_vehicle(self, params: Any = None, current: Any = None) -> PlanProblem:
        """The same problem for another vehicle of the structure, or another current.

        Nothing is built: the planner's NLP takes the vehicle's numbers as
        parameters.

        Parameters
        ----------
        params : VehicleParams or array of shape (p size,), optional
            The vehicle, or its parameter vector ``p``
            (:meth:`VehicleParams.to_vector`, names and units in
            :func:`uv_casadi.model.parameter_layout`), checked by the
            structure's :meth:`~uv_casadi.model.vehicle.ParametricModel.check`.
            Default: this problem's vehicle.
        current : 3 floats, optional
            The current, NED (m/s), in place of the vehicle's
            ``environment.current``; needs the ``current`` term.

        Returns
        -------
        PlanProblem
            ``self`` when neither changes the vehicle.

        Raises
        ------
        InputError
            Naming ``params`` (a vector of the wrong size, NaN, a thruster
            lag, another structure, numbers that are no vehicle, thrust
            bounds that leave no thrust) or ``current``.
        """
        if params is None and current is None:
            return self
        base = self._params
        if params is None:
            vehicle = base
        elif isinstance(params, VehicleParams):
            vehicle = params
        else:
            vehicle = self._params_of_vector(params)
        if current is not None:
            if "current" not in self._model.terms:
                raise InputError(
                    "current",
                    f"needs a model with the 'current' term; {self._model.name} has none",
                )
            vec = check_vector("current", current, 3, unit="m/s", what="[north, east, down]")
            vehicle = vehicle.replace(current=tuple(float(v) for v in vec))
        if vehicle is base or vehicle == base:
            return self
        return PlanProblem(self._model, self._options, vehicle)

    def _params_of_vector(self, p: Any) -> VehicleParams:
        """The vehicle of a parameter vector, checked against the NLP's structure."""
        parametric = self.dynamics_model.parametric
        arr = parametric.layout.check(p, "params")
        tau = float(arr[parametric.layout.index("thrusters.time_constant")])
        if tau != 0:
            raise InputError(
                "params",
                f"must have no thruster lag (the planner transcribes the 12 states [eta; nu]), "
                f"got thrusters.time_constant = {tau:g} s",
            )
        free = arr.copy()  # the planner's dynamics have no saturation: any bound will do
        for key, value in (("thrusters.thrust_min", -np.inf), ("thrusters.thrust_max", np.inf)):
            free[parametric.layout.entry(key).slice] = value
        parametric.check(free, "params")
        if np.array_equal(arr, self.p):
            return self._params
        try:
            return VehicleParams.from_vector(arr, like=self._params)
        except InputError as exc:
            raise InputError("params", f"is not a vehicle: {exc}") from None

    # -- what it is -----------------------------------------------------------------
    @property
    def model(self) -> VehicleModel:
        """The planner's vehicle as given (its kinematics re-simulate the plans)."""
        return self._model

    @property
    def options(self) -> PlanOptions:
        """The planner's options."""
        return self._options

    @property
    def params(self) -> VehicleParams:
        """This problem's vehicle: ``model.params``, or the one of :meth:`for_vehicle`."""
        return self._params

    @cached_property
    def p(self) -> np.ndarray:
        """This problem's vehicle as the parameter vector, shape (p size,), read-only."""
        if self._params is self._model.params:
            return self._model.p
        return _read_only(self._params.to_vector())

    @cached_property
    def params_dict(self) -> dict[str, Any]:
        """``params.to_dict()`` (for the plans' metadata), computed once."""
        if self._params is self._model.params:
            return self._model.params_dict()
        return self._params.to_dict()

    @property
    def euler_model(self) -> VehicleModel:
        """The planner's vehicle in Euler angles, ``model.with_kinematics("euler")``."""
        return self._model.with_kinematics("euler")

    @cached_property
    def dynamics_model(self) -> VehicleModel:
        """The Euler-angle model whose dynamics the NLP integrates (with ``p`` as an input).

        :attr:`euler_model` itself when the thrusters are unbounded;
        otherwise the same vehicle without the saturation (the plan keeps
        within :attr:`thrust_min` and :attr:`thrust_max`, which lie inside
        it, so the two agree wherever the plan goes).  Its ``parametric``
        Functions serve every vehicle of the structure.
        """
        euler = self.euler_model
        if not euler.structure.saturation:
            return euler
        free = euler.params.replace(thrust_min=None, thrust_max=None)
        return build_model(free, terms=list(euler.terms), kinematics="euler")

    @property
    def structure(self) -> ModelStructure:
        """The structure of the NLP's dynamics (Euler angles, no saturation), every vehicle's."""
        return _nlp_structure(self._model.params, self._model.terms)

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
        return float(self._params.hull_radius + self._options.clearance)

    @property
    def reversible(self) -> bool:
        """Every thruster can push both ways (its bounds straddle zero)."""
        return bool(np.all(self._thrust_min < 0))
