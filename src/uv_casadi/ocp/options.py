"""The planner's options: one frozen object, validated once, here.

:class:`PlanOptions` holds everything that fixes the structure of a
planning problem (the grid, the objective, the bounds, the number of
obstacles and waypoints, the solver).  Its constructor checks and converts
every field with :mod:`uv_casadi.validation`, so the rest of
:mod:`uv_casadi.ocp` trusts it.  The options are hashable: :func:`~uv_casadi.ocp.plan`
keys its planners by them.

A plan's size is checked before anything is built (:func:`check_plan_size`):
its NLP takes memory and time in proportion to its RK4 steps (intervals x
substeps), and one that would not fit in memory, or would take hours, is
refused naming ``intervals`` (or ``substeps``).

Only the thrust limits depend on the vehicle: :meth:`PlanOptions.thrust_limits`
broadcasts them to the vehicle's thrusters and intersects them with its
saturation (:attr:`uv_casadi.VehicleParams.thrust_bounds`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..model.params import VehicleParams
from ..validation import (
    check_choice,
    check_instance,
    check_integer,
    check_memory,
    check_number,
    check_vector,
)

__all__ = ["MAX_RK4_STEPS", "OBJECTIVES", "SOLVERS", "PlanOptions", "check_plan_size"]

OBJECTIVES: tuple[str, ...] = ("energy", "time")
"""The objectives: the thrusts' energy (N^2 s, plus a weighted duration with free time), or T."""

SOLVERS: tuple[str, ...] = ("ipopt", "fatrop")
"""The NLP solvers (both bundled with CasADi)."""


BYTES_PER_RK4_STEP = 40e3
"""Memory of one RK4 step of a plan's NLP (bytes): its graph, derivatives and solver.

Measured (peak RSS of ``uv-casadi plan --target 5,0,0,0,0,0``, 4 substeps):
200 / 800 / 3200 / 12800 intervals take 114 / 167 / 398 / 1489 MB with the
``restoring`` model (28 KB a step beyond the first 100 MB), 223 MB at 800
intervals with ``full`` (38 KB a step); the ``full`` model's figure, rounded up."""

BASE_BYTES = 100e6
"""Memory of a plan before its NLP (bytes): the interpreter, CasADi, IPOPT."""

MAX_RK4_STEPS = 100_000
"""The most RK4 steps (intervals x substeps) one plan's NLP may have.

Measured: 800 / 3200 / 12800 intervals of 4 steps take 16 / 77 / 538 s to
build and solve (``restoring``, 2 cores), growing as the 1.4th power of the
size; 100000 steps would take about 23 min, ``--intervals 100000`` (400000)
about 2.7 h.  Set it higher here to plan bigger."""

_MEASURED_STEPS, _MEASURED_S, _GROWTH = 51_200, 538.0, 1.4


def check_plan_size(intervals: int, substeps: int) -> None:
    """Refuse, before anything is built, a plan too big for this machine or too slow.

    Parameters
    ----------
    intervals, substeps : int
        The plan's shooting intervals and RK4 steps per interval (validated).

    Raises
    ------
    InputError
        Naming ``intervals`` (``substeps`` when it is the larger factor), with
        the estimate: memory beyond half of what this machine has available
        (:func:`uv_casadi.validation.check_memory`), or more than
        :data:`MAX_RK4_STEPS` steps, with the time they would take.
    """
    name = "substeps" if substeps > intervals else "intervals"
    steps = intervals * substeps
    what = f"an NLP of {intervals} intervals of {substeps} RK4 steps"
    check_memory(name, BASE_BYTES + BYTES_PER_RK4_STEP * steps, what)
    if steps > MAX_RK4_STEPS:
        seconds = _MEASURED_S * (steps / _MEASURED_STEPS) ** _GROWTH
        took = f"{seconds / 3600:.2g} h" if seconds >= 3600 else f"{seconds / 60:.2g} min"
        raise InputError(
            name,
            f"asks for {what} ({steps} steps): more than the {MAX_RK4_STEPS} a plan may have, "
            f"it would take about {took} to build and solve (12800 intervals of 4 steps take "
            "9 min on 2 cores, and the time grows faster than the size): use fewer intervals "
            "or substeps",
        )


def _is_sequence(value: Any) -> bool:
    return isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim > 0)


def _thrust(name: str, value: Any) -> float | tuple[float, ...]:
    """One finite number (every thruster) or one per thruster (N)."""
    if not _is_sequence(value):
        return check_number(name, value, unit="N")
    arr = check_vector(name, value, max(len(value), 1), unit="N", what="(one per thruster)")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class PlanOptions:
    """The options of a :class:`~uv_casadi.ocp.Planner`, validated.

    Every field is checked and converted when the object is made (an
    :class:`~uv_casadi.errors.InputError` names the argument otherwise); the
    meaning of each is documented on :class:`~uv_casadi.ocp.Planner`, whose
    keyword arguments these are.

    Attributes
    ----------
    intervals : int
        Shooting intervals N (at least 2).
    t_final : float
        Duration (s); the initial guess of the duration with free time.
    free_time : bool
    objective : {"energy", "time"}
    time_weight : float
        Weight (N^2) of T in the energy objective with free time.
    t_bounds : (float, float)
        0 < min < max (s), the duration's bounds with free time.
    substeps : int
        RK4 steps per interval (at least 1).
    thrust_min, thrust_max : float or tuple of float
        The planner's own thrust bounds (N), one value or one per thruster;
        the vehicle's saturation is applied on top (:meth:`thrust_limits`).
    rate_max : float or None
        Bound on |df/dt| (N/s).
    depth_window : (float, float) or None
        (z_min, z_max) (m, down positive), z_min < z_max.
    obstacles : int
        Number of spherical obstacles.
    clearance : float
        Margin (m) kept from each obstacle on top of the hull radius.
    waypoints : tuple of float
        Fractions of T in (0, 1), each on its own inner grid point.
    target_tolerance : (float, float)
        End position (m) and attitude (rad) tolerance.
    end_speed_tolerance : float
        |nu| components at the end within this (m/s, rad/s).
    end_velocity : tuple of 6 float
        The body velocity to end with (m/s, rad/s); at rest by default.
    solver : {"ipopt", "fatrop"}
    compiled : bool
    warm_newton : bool
        As asked; :attr:`newton` says whether the corrector is tried.
    solver_options : dict
        Passed to the solver (not part of the hash).
    """

    intervals: int = 100
    t_final: float = 20.0
    free_time: bool = False
    objective: str = "energy"
    time_weight: float = 0.0
    t_bounds: tuple[float, float] = (1.0, 200.0)
    substeps: int = 4
    thrust_min: float | tuple[float, ...] = -40.0
    thrust_max: float | tuple[float, ...] = 40.0
    rate_max: float | None = None
    depth_window: tuple[float, float] | None = None
    obstacles: int = 0
    clearance: float = 0.2
    waypoints: tuple[float, ...] = ()
    target_tolerance: tuple[float, float] = (0.0, 0.0)
    end_speed_tolerance: float = 0.0
    end_velocity: tuple[float, ...] = (0.0,) * 6
    solver: str = "ipopt"
    compiled: bool = False
    warm_newton: bool = True
    solver_options: Mapping[str, Any] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        intervals = check_integer("intervals", self.intervals, minimum=2)
        put("intervals", intervals)
        put("substeps", check_integer("substeps", self.substeps, minimum=1))
        check_plan_size(intervals, self.substeps)
        for name in ("free_time", "compiled", "warm_newton"):
            check_instance(name, getattr(self, name), bool, "True or False")
        objective = check_choice("objective", self.objective, OBJECTIVES)
        solver = check_choice("solver", self.solver, SOLVERS)
        put("t_final", check_number("t_final", self.t_final, unit="s", positive=True))
        lo_t, hi_t = check_vector("t_bounds", self.t_bounds, 2, unit="s", what="(min, max)")
        if not 0 < lo_t < hi_t:
            raise InputError("t_bounds", f"must satisfy 0 < min < max (s), got {self.t_bounds!r}")
        put("t_bounds", (float(lo_t), float(hi_t)))
        weight = check_number("time_weight", self.time_weight, unit="N^2", non_negative=True)
        put("time_weight", weight)
        if objective == "time" and not self.free_time:
            raise InputError("objective", "'time' needs free_time=True")
        if self.free_time and objective == "energy" and not weight > 0:
            raise InputError(
                "time_weight",
                "must be positive with free time and the energy objective (without it the "
                f"cheapest plan takes for ever), got {weight:g}",
            )
        lo, hi = _thrust("thrust_min", self.thrust_min), _thrust("thrust_max", self.thrust_max)
        put("thrust_min", lo)
        put("thrust_max", hi)
        comparable = np.size(lo) == np.size(hi) or 1 in (np.size(lo), np.size(hi))
        if comparable and np.any(np.asarray(lo) > np.asarray(hi)):
            raise InputError("thrust_min", f"must not exceed thrust_max, got {lo!r} and {hi!r} (N)")
        if self.rate_max is not None:
            put("rate_max", check_number("rate_max", self.rate_max, unit="N/s", positive=True))
        if self.depth_window is not None:
            zl, zh = check_vector("depth_window", self.depth_window, 2, unit="m",
                                  what="(z_min, z_max)")  # fmt: skip
            if not zl < zh:
                raise InputError(
                    "depth_window",
                    f"must be (z_min, z_max) with z_min < z_max (m), got {self.depth_window!r}",
                )
            put("depth_window", (float(zl), float(zh)))
        put("obstacles", check_integer("obstacles", self.obstacles, minimum=0))
        put("clearance", check_number("clearance", self.clearance, unit="m", non_negative=True))
        put("waypoints", self._waypoints(intervals))
        pos_tol, att_tol = check_vector("target_tolerance", self.target_tolerance, 2,
                                        unit="m, rad", what="(position, attitude)",
                                        non_negative=True)  # fmt: skip
        put("target_tolerance", (float(pos_tol), float(att_tol)))
        put("end_speed_tolerance", check_number("end_speed_tolerance", self.end_speed_tolerance,
                                                unit="m/s, rad/s", non_negative=True))  # fmt: skip
        velocity = (0.0,) * 6 if self.end_velocity is None else self.end_velocity
        end = check_vector(
            "end_velocity", velocity, 6, unit="m/s, rad/s", what="[u, v, w, p, q, r]"
        )
        put("end_velocity", tuple(float(v) for v in end))
        if solver == "fatrop" and (self.free_time or self.rate_max is not None):
            raise InputError(
                "solver",
                "'fatrop' needs the problem stage by stage, so fixed time and no rate_max "
                "(a free duration and a rate bound couple the stages); use 'ipopt'",
            )
        options = {} if self.solver_options is None else self.solver_options
        check_instance("solver_options", options, Mapping, "of solver option names to values")
        put("solver_options", dict(options))

    def _waypoints(self, intervals: int) -> tuple[float, ...]:
        value = self.waypoints
        if not _is_sequence(value):
            raise InputError("waypoints", f"must be a sequence of fractions of T, got {value!r}")
        fractions = check_vector("waypoints", value, len(value), what="(fractions of T)")
        if any(not 0 < w < 1 for w in fractions):
            raise InputError(
                "waypoints", f"must be fractions of T in (0, 1), got {fractions.tolist()}"
            )
        stages = [round(w * intervals) for w in fractions]
        if any(not 0 < k < intervals for k in stages) or len(set(stages)) < len(stages):
            raise InputError(
                "waypoints",
                f"must each fall on its own grid point strictly inside the plan; fractions "
                f"{fractions.tolist()} fall on points {stages} of 0..{intervals} (use more "
                "intervals or spread them out)",
            )
        return tuple(float(w) for w in fractions)

    @property
    def newton(self) -> bool:
        """Warm re-solves try the Newton corrector: ``warm_newton`` and a fixed duration."""
        return self.warm_newton and not self.free_time

    @property
    def waypoint_stages(self) -> tuple[int, ...]:
        """The grid point (0..N) of each waypoint."""
        return tuple(round(w * self.intervals) for w in self.waypoints)

    def thrust_limits(self, params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
        """The thrust bounds a plan keeps (N): these options' and the vehicle's, intersected.

        Parameters
        ----------
        params : VehicleParams
            The vehicle; its ``thrust_bounds`` (its thrusters' saturation,
            +-inf where unbounded) apply on top of ``thrust_min`` and
            ``thrust_max``, so a plan never asks for more than the vehicle
            delivers.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Lower and upper bounds, each of shape (n_thrusters,), finite.

        Raises
        ------
        InputError
            When the bounds are not one value or one per thruster, or leave
            no thrust between them.
        """
        n = params.n_thrusters
        own = []
        for name in ("thrust_min", "thrust_max"):
            value = getattr(self, name)
            if np.size(value) not in (1, n):
                raise InputError(
                    name, f"must be 1 or {n} numbers (one per thruster, N), got {np.size(value)}"
                )
            own.append(np.broadcast_to(np.asarray(value, dtype=float), (n,)))
        vehicle_lo, vehicle_hi = params.thrust_bounds
        lo, hi = np.maximum(own[0], vehicle_lo), np.minimum(own[1], vehicle_hi)
        if np.any(own[0] > own[1]):
            raise InputError(
                "thrust_min",
                f"must not exceed thrust_max, got {own[0].tolist()} and {own[1].tolist()} (N)",
            )
        if np.any(lo > hi):
            raise InputError(
                "thrust_min",
                f"and thrust_max leave no thrust within the vehicle's own limits "
                f"(VehicleParams.thrust_min {vehicle_lo.tolist()}, thrust_max "
                f"{vehicle_hi.tolist()} N): got {own[0].tolist()} and {own[1].tolist()} N",
            )
        return lo.copy(), hi.copy()

    def describe(self) -> dict[str, Any]:
        """JSON-ready: every option, by name."""
        return {
            "intervals": self.intervals,
            "substeps": self.substeps,
            "t_final": self.t_final,
            "free_time": self.free_time,
            "objective": self.objective,
            "time_weight": self.time_weight,
            "thrust_min": self.thrust_min,
            "thrust_max": self.thrust_max,
            "rate_max": self.rate_max,
            "depth_window": self.depth_window,
            "obstacles": self.obstacles,
            "clearance": self.clearance,
            "waypoints": list(self.waypoints),
            "target_tolerance": list(self.target_tolerance),
            "end_speed_tolerance": self.end_speed_tolerance,
            "solver": self.solver,
            "compiled": self.compiled,
            "warm_newton": self.warm_newton,
            "solver_options": dict(self.solver_options),
        }
