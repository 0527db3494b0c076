"""Optimal manoeuvres: thrust profiles that take the vehicle to a target pose.

:class:`Planner` puts the parts of :mod:`uv_casadi.ocp` together, as
python-control's ``solve_ocp`` does (problem, ``compute_trajectory``,
result) and rockit splits a problem from its transcription:

1. its options are checked once (:class:`~uv_casadi.ocp.options.PlanOptions`)
   and, with the vehicle, make the problem
   (:class:`~uv_casadi.ocp.problem.PlanProblem`: the Euler-angle model, the
   thrust limits);
2. each :meth:`Planner.solve` checks its request
   (:class:`~uv_casadi.ocp.request.PlanRequest`) and refuses what cannot be
   done (:mod:`~uv_casadi.ocp.feasibility`);
3. on the first solve the problem is transcribed to an NLP by multiple
   shooting (:class:`~uv_casadi.ocp.transcription.Transcription`) and its
   solver built (:class:`~uv_casadi.ocp.solvers.NlpSolvers`, IPOPT or FATROP,
   compiled or not), once per planner;
4. the solve starts from a kinematic guess (:mod:`~uv_casadi.ocp.guess`) or
   a previous plan, tries the Newton corrector on warm re-solves
   (:mod:`~uv_casadi.ocp.corrector`), and returns a
   :class:`~uv_casadi.ocp.result.PlanResult`.

The vehicle's numbers (the vector ``p`` of :meth:`VehicleParams.to_vector`,
the current among them) are parameters of the NLP, like the start and the
target: ``solve(..., params=other_vehicle)`` or ``solve(..., current=...)``
re-solves for another vehicle of the planner's structure, or another
current, with the same NLP and solver (no build, no compilation), and a
warm start from a plan of the previous vehicle may be finished by the
Newton corrector.  The checks, the guess and the thrust bounds are that
vehicle's.

:func:`plan` keeps the planners it builds in :data:`PLANNERS`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from ..caching import BoundedCache
from ..errors import InfeasibleRequestError, InputError
from ..model.params import VehicleParams
from ..model.vehicle import VehicleModel
from ..simulation.results import Trajectory
from ..validation import check_instance
from .corrector import CorrectorResult, NewtonCorrector
from .feasibility import check_request, one_way_reason
from .guess import initial_guess, shifted_guess
from .options import PlanOptions
from .problem import PITCH_LIMIT, PlanProblem
from .request import (
    UNSET,
    PlanRequest,
    obstacle_array,
    request_size,
    resolve_x0,
    start_state,
    target_pose,
)
from .result import PlanResult, PlanSolution, resimulation_error
from .solvers import CONVERGED, NlpSolvers, outcome_message, solver_status
from .transcription import Layout, Transcription

__all__ = [
    "PITCH_LIMIT",
    "PLANNERS",
    "InfeasibleRequestError",
    "PlanResult",
    "Planner",
    "plan",
    "planner_for",
]


class Planner:
    """A multiple-shooting NLP for one problem structure, re-solvable.

    Parameters
    ----------
    model : VehicleModel
        The vehicle, in any kinematics (the planner works in its Euler
        form); no thruster lag.
    intervals : int
        Number of shooting intervals N (default 100).
    t_final : float
        Duration (s) for fixed time, and the initial guess for free time.
    free_time : bool
        Optimise the duration too, within ``t_bounds``.
    objective : {"energy", "time"}
        ``energy``: integral of the squared thrusts (N^2 s), plus
        ``time_weight`` T with free time; ``time``: T (needs free time).
    time_weight : float
        Weight (N^2) of T in the energy objective when the time is free.
    t_bounds : (float, float)
        Bounds on T with free time (s).
    substeps : int
        RK4 steps per interval (default 4).
    thrust_min, thrust_max : float or n_thrusters floats
        The planner's thrust bounds (N), default -40 and 40; 0..40 is
        one-way thrust.  The vehicle's own limits
        (``VehicleParams.thrust_min``/``thrust_max``, its saturation) apply
        on top: a plan keeps within both (:attr:`thrust_min`,
        :attr:`thrust_max` for ``model``'s vehicle; a solve for another
        vehicle, ``solve(..., params=...)``, keeps within that vehicle's).
    rate_max : float or None
        Bound on the thrust rate |df/dt| (N/s) between intervals.
    depth_window : (float, float) or None
        z_min <= z <= z_max (m, down positive) on the grid.
    obstacles : int
        Number of spherical obstacles (their centres and radii are given to
        :meth:`solve`).
    clearance : float
        Margin (m) kept between the hull centre line's grid points and each
        obstacle's surface, on top of the hull radius.
    waypoints : sequence of float
        Times, as fractions of T in (0, 1), at which the positions given to
        :meth:`solve` are passed.
    target_tolerance : (float, float)
        Position (m) and attitude (rad) tolerance at the end; (0, 0) is exact.
    end_speed_tolerance : float
        |nu| components at the end within this (m/s, rad/s); 0 is at rest.
    end_velocity : 6 floats or None
        The body velocity to end with (default at rest).
    solver : {"ipopt", "fatrop"}
        ``ipopt`` (default): the robust choice, for every option, and the one
        that reports infeasibility.  ``fatrop``: FATROP, the interior-point
        solver bundled with CasADi that factorises the KKT system stage by
        stage (a Riccati recursion); fixed time and no ``rate_max`` only
        (both couple the stages).  Known limitation of FATROP 1.1.8: on
        coarse grids it can stall inside one iteration and never return
        (seen with the restoring model, 10 intervals of 1.5 s, where IPOPT
        takes 6 iterations; possibly casadi issue 3857, a frozen solve when
        a trial point is not finite); keep its steps at about 0.5 s or
        less, or use IPOPT.
    compiled : bool
        Generate C for the NLP's functions and their derivatives, compile it
        once (about 10 s of gcc) and cache the library on disk (see
        :mod:`uv_casadi.simulation.compiled`): later planners with the same
        structure, in any process, load it in milliseconds.  Falls back to
        CasADi's interpreter with a :class:`~uv_casadi.errors.CompilerWarning`
        where no compiler works.
    warm_newton : bool
        Warm re-solves (``solve(..., warm_start=plan)``) first try the Newton
        corrector (:mod:`uv_casadi.ocp.corrector`): Newton's method on the KKT
        conditions with the previous plan's active set, a banded solve per
        step.  Its result is kept only if it is a KKT point of the whole
        problem (every constraint and bound holds, every active multiplier
        has the right sign); otherwise the warm-started solver takes over.
        Fixed time only (a free duration couples every stage).  Default True.
    solver_options : dict
        Passed to the solver (e.g. ``{"ipopt.max_iter": 300}``).

    Raises
    ------
    InputError
        On an option that is not what was expected, named.

    Notes
    -----
    The NLP is one per *structure*: the model's (``model.structure``: its
    terms, thruster count, centre of gravity at the origin or not, axial
    thrusters or not, ``strip_points``; no thruster lag) and the options.
    Every vehicle of that structure is a parameter vector of it, and the
    thrust bounds are the variables' bounds, set per solve (so a vehicle
    with or without saturation is the same structure to the planner):
    ``solve(..., params=...)`` re-solves for one without a build, and with
    ``compiled=True`` the library is found in the disk cache by the
    structure alone, for any vehicle and in any process.
    """

    def __init__(
        self,
        model: VehicleModel,
        *,
        intervals: int = 100,
        t_final: float = 20.0,
        free_time: bool = False,
        objective: str = "energy",
        time_weight: float = 0.0,
        t_bounds: tuple[float, float] = (1.0, 200.0),
        substeps: int = 4,
        thrust_min: Any = -40.0,
        thrust_max: Any = 40.0,
        rate_max: float | None = None,
        depth_window: tuple[float, float] | None = None,
        obstacles: int = 0,
        clearance: float = 0.2,
        waypoints: Sequence[float] = (),
        target_tolerance: tuple[float, float] = (0.0, 0.0),
        end_speed_tolerance: float = 0.0,
        end_velocity: Any = None,
        solver: str = "ipopt",
        compiled: bool = False,
        warm_newton: bool = True,
        solver_options: dict[str, Any] | None = None,
    ) -> None:
        check_instance("model", model, VehicleModel, "build one with build_model")
        settings: dict[str, Any] = {
            "intervals": intervals, "t_final": t_final, "free_time": free_time,
            "objective": objective, "time_weight": time_weight, "t_bounds": t_bounds,
            "substeps": substeps, "thrust_min": thrust_min, "thrust_max": thrust_max,
            "rate_max": rate_max, "depth_window": depth_window, "obstacles": obstacles,
            "clearance": clearance, "waypoints": waypoints,
            "target_tolerance": target_tolerance, "end_speed_tolerance": end_speed_tolerance,
            "end_velocity": end_velocity, "solver": solver, "compiled": compiled,
            "warm_newton": warm_newton, "solver_options": solver_options,
        }  # fmt: skip
        self._setup(PlanProblem(model, PlanOptions(**settings)))

    @classmethod
    def from_options(cls, model: VehicleModel, options: PlanOptions) -> Planner:
        """A planner of already validated options.

        Parameters
        ----------
        model : VehicleModel
        options : PlanOptions
        """
        planner = cls.__new__(cls)
        planner._setup(PlanProblem(model, options))
        return planner

    def _setup(self, problem: PlanProblem) -> None:
        self._problem = problem
        self._transcription: Transcription | None = None
        self._solvers: NlpSolvers | None = None

    # -- what it is -------------------------------------------------------------
    @property
    def problem(self) -> PlanProblem:
        """The vehicle, the options and their thrust limits."""
        return self._problem

    @property
    def options(self) -> PlanOptions:
        """The validated options."""
        return self._problem.options

    @property
    def model(self) -> VehicleModel:
        """The vehicle as given (plans re-simulate in its kinematics; the default vehicle of
        :meth:`solve`)."""
        return self._problem.model

    @property
    def euler_model(self) -> VehicleModel:
        """The Euler-angle form the planner works in, ``model.with_kinematics("euler")``."""
        return self._problem.euler_model

    @property
    def thrust_min(self) -> np.ndarray:
        """Lower thrust bound a plan keeps (N), per thruster: the planner's and :attr:`model`'s
        (another vehicle's: :meth:`vehicle_problem`)."""
        return self._problem.thrust_min

    @property
    def thrust_max(self) -> np.ndarray:
        """Upper thrust bound a plan keeps (N), per thruster: the planner's and :attr:`model`'s
        (another vehicle's: :meth:`vehicle_problem`)."""
        return self._problem.thrust_max

    @property
    def solver(self) -> str:
        """The solver, ``"ipopt"`` or ``"fatrop"`` (its CasADi object is :attr:`nlp_solver`)."""
        return self.options.solver

    @property
    def intervals(self) -> int:
        """Number of shooting intervals N."""
        return self.options.intervals

    @property
    def t_final(self) -> float:
        """The duration (s) (its initial guess with free time)."""
        return self.options.t_final

    @property
    def free_time(self) -> bool:
        """Whether the duration is optimised."""
        return self.options.free_time

    @property
    def clearance(self) -> float:
        """Margin (m) kept from the obstacles on top of the hull radius."""
        return self.options.clearance

    @property
    def compiled(self) -> bool:
        """Whether the NLP was asked compiled (see :attr:`compiled_library` for whether it is)."""
        return self.options.compiled

    @property
    def warm_newton(self) -> bool:
        """Whether warm re-solves try the Newton corrector (``warm_newton`` and fixed time)."""
        return self.options.newton

    # -- the NLP and its solvers ----------------------------------------------
    @property
    def built(self) -> bool:
        """Whether the NLP and its solver exist (they are built on the first solve)."""
        return self._solvers is not None

    def build(self) -> None:
        """Build the NLP and its solver (once; :meth:`solve` calls it when needed)."""
        if self._solvers is None:
            self._transcription = Transcription(self._problem)
            self._solvers = NlpSolvers(self._transcription, self.options)

    @property
    def transcription(self) -> Transcription:
        """The NLP (variables, bounds, constraints, objective; built on first use)."""
        self.build()
        assert self._transcription is not None
        return self._transcription

    @property
    def solvers(self) -> NlpSolvers:
        """The NLP's solvers (built on first use)."""
        self.build()
        assert self._solvers is not None
        return self._solvers

    @property
    def nlp_solver(self) -> ca.Function:
        """The CasADi ``nlpsol`` of cold solves (built on first use)."""
        return self.solvers.cold

    @property
    def compiled_library(self) -> str | None:
        """Path of the compiled NLP library in use; None when interpreted or not built."""
        return None if self._solvers is None else self._solvers.compiled_library

    @property
    def corrector(self) -> NewtonCorrector | None:
        """The Newton corrector of warm re-solves (built on first use), None where there is
        none (see :attr:`uv_casadi.ocp.solvers.NlpSolvers.corrector`)."""
        return self.solvers.corrector

    # -- requests -----------------------------------------------------------------
    def request(
        self,
        target: Any,
        x0: Any = None,
        *,
        obstacles: Any = (),
        waypoints: Any = (),
    ) -> PlanRequest:
        """A request checked against this planner's structure.

        Parameters
        ----------
        target : 6 floats
            Target pose [x, y, z, phi, theta, psi] (m, rad).
        x0 : 6 or 12 floats, optional
            Start: a pose at rest, or a full state (m, rad, m/s, rad/s); at
            rest at the origin by default.
        obstacles : sequence of (x, y, z, r), optional
            As many spheres as the planner was built for (m).
        waypoints : sequence of (x, y, z), optional
            One position per waypoint fraction (m).

        Returns
        -------
        PlanRequest
            ``x0`` (12,), ``target`` (6,), ``obstacles`` (k, 4), ``waypoints``
            (j, 3), and the NLP's ``parameters``.

        Raises
        ------
        InputError
            On malformed arguments, named.
        """
        return PlanRequest.create(self.options, target, x0, obstacles, waypoints)

    def vehicle_problem(self, params: Any = None, current: Any = None) -> PlanProblem:
        """The problem for the vehicle of a solve (see :meth:`PlanProblem.for_vehicle
        <uv_casadi.ocp.problem.PlanProblem.for_vehicle>`); nothing is built.

        Parameters
        ----------
        params, current : optional
            As for :meth:`solve`.

        Returns
        -------
        PlanProblem
            :attr:`problem` itself for the planner's own vehicle; its
            ``thrust_min``/``thrust_max`` (N, shape (n_thrusters,)) are the
            bounds a plan for that vehicle keeps, its ``p`` the numbers the
            NLP is given.

        Raises
        ------
        InputError
            Naming ``params`` (another structure, a thruster lag, a vector of
            the wrong size or with NaN, no thrust left) or ``current``.
        """
        return self._problem.for_vehicle(params, current)

    def check(
        self,
        x0: Any = None,
        target: Any = None,
        obstacles: Any = (),
        waypoints: Any = (),
        *,
        params: Any = None,
        current: Any = None,
        start: Any = UNSET,
    ) -> None:
        """Refuse, with the reason, what the vehicle can never do (before solving).

        Parameters
        ----------
        x0 : 6 or 12 floats, optional
            Start: a pose at rest, or a full state [x, y, z, phi, theta,
            psi, u, v, w, p, q, r] (m, rad, m/s, rad/s); at rest at the
            origin by default.
        target : 6 floats
            Target pose (m, rad).
        obstacles, waypoints : optional
            As for :meth:`solve`.
        params, current : optional
            The vehicle, as for :meth:`solve` (its thrust bounds and mass
            give the reach).
        start : optional
            Deprecated name of ``x0``.

        Raises
        ------
        InputError
            On malformed arguments.
        InfeasibleRequestError
            With the reason (see :mod:`uv_casadi.ocp.feasibility`).
        """
        x0 = resolve_x0(x0, start)
        problem = self.vehicle_problem(params, current)
        check_request(problem, self.request(target, x0, obstacles=obstacles,
                                            waypoints=waypoints))  # fmt: skip

    @property
    def layout(self) -> Layout:
        """Where states, thrusts and T sit in the decision vector (no build needed)."""
        return Layout.of(self._problem)

    def initial_guess(
        self,
        x0: Any = None,
        target: Any = None,
        obstacles: Any = None,
        *,
        params: Any = None,
        current: Any = None,
        start: Any = UNSET,
    ) -> np.ndarray:
        """The cold solve's starting point (see :func:`uv_casadi.ocp.guess.initial_guess`).

        Parameters
        ----------
        x0 : 6 or 12 floats, optional
            Start state (m, rad, m/s, rad/s); at rest at the origin by default.
        target : 6 floats
            Target pose (m, rad).
        obstacles : sequence of (x, y, z, r), optional
            As many as the planner was built for (m), to go around; none by default.
        params, current : optional
            The vehicle, as for :meth:`solve` (its thrust bounds and hull radius).
        start : optional
            Deprecated name of ``x0``.

        Returns
        -------
        numpy.ndarray, shape (n_w,)
            The decision vector (see :attr:`layout`).
        """
        x = start_state(resolve_x0(x0, start))
        obs = None if obstacles is None else obstacle_array(obstacles, self.options.obstacles)
        problem = self.vehicle_problem(params, current)
        return initial_guess(problem, self.layout, x, target_pose(target, x), obs)

    def shifted_guess(
        self, previous: PlanResult, request: PlanRequest, problem: PlanProblem | None = None
    ) -> np.ndarray:
        """A warm solve's starting point: ``previous``'s solution moved to a new request.

        Parameters
        ----------
        previous : PlanResult
            A plan of this planner's structure (for any vehicle of it).
        request : PlanRequest
            The new request (:meth:`request`): its start and target are used.
        problem : PlanProblem, optional
            The new solve's vehicle (:meth:`vehicle_problem`), whose thrust
            bounds the thrusts are clipped into; default the planner's own.

        Returns
        -------
        numpy.ndarray, shape (n_w,)
            The previous decision vector with its states blended to the new
            start and target (see :func:`uv_casadi.ocp.guess.shifted_guess`).
        """
        solution = self._warm_solution(previous)
        problem = self._problem if problem is None else problem
        return shifted_guess(self.layout, solution, request.x0, request.target,
                             problem.thrust_min, problem.thrust_max)  # fmt: skip

    def _warm_solution(self, warm_start: Any) -> PlanSolution:
        check_instance("warm_start", warm_start, PlanResult, "a previous plan")
        solution = warm_start.solution
        n_w, n_g = self.layout.n_w, self.transcription.n_g
        if solution is None:
            raise InputError("warm_start", "has no solution to start from (a result made by hand)")
        if solution.x.size != n_w or solution.lam_g.size != n_g:
            raise InputError(
                "warm_start",
                f"is a plan of another problem structure ({solution.x.size} variables and "
                f"{solution.lam_g.size} constraints, not {n_w} and {n_g})",
            )
        return solution

    # -- solve ------------------------------------------------------------------
    def solve(
        self,
        target: Any,
        x0: Any = None,
        *,
        obstacles: Any = (),
        waypoints: Any = (),
        warm_start: PlanResult | None = None,
        params: VehicleParams | Any = None,
        current: Any = None,
        check: bool = True,
        start: Any = UNSET,
    ) -> PlanResult:
        """Plan from ``x0`` to ``target``.

        Parameters
        ----------
        target : 6 floats
            Target pose [x, y, z, phi, theta, psi] (m, rad); the yaw is taken
            modulo 2 pi (the turn nearest the start heading is aimed at).
        x0 : 6 or 12 floats, optional
            The start: a pose at rest, or a full state [x, y, z, phi, theta,
            psi, u, v, w, p, q, r] (m, rad, m/s, rad/s).  Default: at rest at
            the origin.
        obstacles : sequence of (x, y, z, r), optional
            Exactly as many spheres as the planner was built for (m).
        waypoints : sequence of (x, y, z), optional
            One position per waypoint fraction given at construction (m).
        warm_start : PlanResult, optional
            Start from this plan's solution (and multipliers), moved to the
            new start and target (its thrusts clipped into this solve's
            bounds); with ``warm_newton`` the Newton corrector tries first,
            also when the plan was made for another vehicle or current.
        params : VehicleParams or array of shape (p size,), optional
            The vehicle to plan for, when it is not :attr:`model`'s: a
            :class:`~uv_casadi.VehicleParams` or its parameter vector ``p``
            (:meth:`VehicleParams.to_vector`; names and units in
            :func:`uv_casadi.model.parameter_layout`), of the planner's
            structure (see the Notes of :class:`Planner`: any numbers of
            :attr:`model`'s structure, the thrust bounds finite or not).  It
            is a parameter of the NLP: nothing is built.  The checks, the
            guess and the thrust bounds are this vehicle's.
        current : 3 floats, optional
            The current, NED [north, east, down] (m/s), in place of the
            vehicle's ``environment.current`` (needs the ``current`` term);
            e.g. an estimator's current, step by step.
        check : bool
            Run :meth:`check` first (default).
        start : optional
            Deprecated name of ``x0`` (a :class:`DeprecationWarning`).

        Returns
        -------
        PlanResult
            Its trajectory's ``meta["params"]`` is the vehicle planned for,
            and its solution's ``parameters`` end with that vehicle's ``p``.

        Raises
        ------
        InputError
            On malformed arguments, named (``params`` of another structure
            among them).
        InfeasibleRequestError
            When :meth:`check` refuses the request (nothing is built or solved).
        """
        x0 = resolve_x0(x0, start)
        req = self.request(target, x0, obstacles=obstacles, waypoints=waypoints)
        problem = self.vehicle_problem(params, current)
        if check:
            check_request(problem, req)
        self.build()
        tr, solvers = self.transcription, self.solvers
        nlp_params = tr.parameters(req, problem.p)
        if problem is self._problem:
            lbx, ubx = tr.lbx, tr.ubx
        else:  # the thrust bounds of this vehicle: the variables' bounds, per solve
            lbx, ubx = tr.variable_bounds(problem.thrust_min, problem.thrust_max)
        args: dict[str, Any] = {
            "p": nlp_params, "lbx": lbx, "ubx": ubx, "lbg": tr.lbg, "ubg": tr.ubg,
        }  # fmt: skip
        previous = None if warm_start is None else self._warm_solution(warm_start)
        if previous is not None:
            args["x0"] = shifted_guess(tr.layout, previous, req.x0, req.target,
                                       problem.thrust_min, problem.thrust_max)  # fmt: skip
            args["lam_x0"] = previous.lam_x
            args["lam_g0"] = previous.lam_g
        else:
            args["x0"] = initial_guess(problem, tr.layout, req.x0, req.target, req.obstacles)
        t0 = time.perf_counter()
        newton: CorrectorResult | None = None
        corrector = solvers.corrector if previous is not None and self.warm_newton else None
        if corrector is not None and previous is not None:
            newton = corrector.solve(args["x0"], previous.lam_g, previous.lam_x, nlp_params,
                                     previous=(previous.x, previous.g), lbx=lbx,
                                     ubx=ubx)  # fmt: skip
        if newton is not None and newton.success:
            sol: dict[str, Any] = {
                "x": newton.w, "f": newton.cost, "lam_x": newton.lam_x, "lam_g": newton.lam_g,
            }  # fmt: skip
            stats: dict[str, Any] = {"iter_count": newton.iterations}
            method = "newton"
            status = "Solve_Succeeded"  # only a verified KKT point is returned by it
        else:
            # the warm-start solver is built on first need (not when Newton succeeds),
            # and its construction is not part of the solve time
            t_build = time.perf_counter()
            nlpsol = solvers.warm if previous is not None else solvers.cold
            t0 += time.perf_counter() - t_build
            sol = nlpsol(**args)
            stats = nlpsol.stats()
            method = self.solver
            status = solver_status(self.solver, stats)
        elapsed = time.perf_counter() - t0
        w = np.asarray(sol["x"]).ravel()
        g = tr.constraints(w, nlp_params)
        viol = tr.max_violation(w, g, lbx, ubx)
        success = bool(status in CONVERGED and viol < 1e-6)
        iterations = int(stats.get("iter_count", 0))
        X, U, T = tr.layout.unpack(w)
        message = outcome_message(
            solver=self.solver,
            method=method,
            status=status,
            success=success,
            iterations=iterations,
            max_violation=viol,
            newton_reason=None if newton is None else newton.reason,
            one_way_reason="" if success else one_way_reason(problem),
        )
        traj = Trajectory(
            t=np.linspace(0.0, T, self.intervals + 1),
            state=X,
            thrust=np.vstack([U, U[-1:]]),
            meta={
                "model": self.model.describe(),
                "params": problem.params_dict,
                "planner": self._describe(problem),
                "solver": {
                    "method": method,
                    "status": status,
                    "iterations": iterations,
                    "newton": None if newton is None else newton.reason or "converged",
                },
            },
        )
        return PlanResult(
            trajectory=traj,
            success=success,
            status=status,
            iterations=iterations,
            cost=float(sol["f"]),
            solve_time=elapsed,
            max_violation=viol,
            t_final=T,
            message=message,
            method=method,
            solution=PlanSolution(
                x=w,
                lam_g=np.asarray(sol["lam_g"]).ravel(),
                lam_x=np.asarray(sol["lam_x"]).ravel(),
                g=g,
                parameters=nlp_params,
                target=req.target,
            ),
        )

    # -- afterwards -------------------------------------------------------------
    def resimulation_error(self, result: PlanResult, factor: int = 10) -> tuple[float, float]:
        """End error (m, rad) of the plan's thrusts re-simulated at a ``factor`` finer step.

        Uses the user's model (quaternion kinematics by default) for the vehicle
        the plan was made for (the ``p`` at the end of its solution's
        parameters) and the compiled rollout (see
        :func:`uv_casadi.ocp.result.resimulation_error`); a large error means
        the plan's integration is too coarse for this model (an unstable hull
        amplifies it): raise ``substeps``.
        """
        return resimulation_error(self.plan_model(result), result.trajectory, factor)

    def plan_model(self, result: PlanResult) -> VehicleModel:
        """The vehicle a plan was made for, in :attr:`model`'s terms and kinematics.

        :attr:`model` itself for its own numbers (or a result without a
        solution); otherwise ``model.with_params`` of the vehicle whose ``p``
        the plan's NLP parameters end with.
        """
        solution = result.solution
        model = self.model
        n_request = request_size(self.options)
        if solution is None or solution.parameters.size != n_request + model.p.size:
            return model
        p = solution.parameters[n_request:]
        if np.array_equal(p, model.p):
            return model
        return model.with_params(VehicleParams.from_vector(p, like=model.params))

    def describe(self) -> dict[str, Any]:
        """JSON-ready description of the problem structure and options.

        ``thrust_min``/``thrust_max`` are the limits the plans for
        :attr:`model` keep (the planner's and the vehicle's; a plan's own
        are in its ``meta["planner"]``), ``warm_newton`` whether the
        corrector is tried.
        """
        return self._describe(self._problem)

    def _describe(self, problem: PlanProblem) -> dict[str, Any]:
        out = self.options.describe()
        out["thrust_min"] = problem.thrust_min.tolist()
        out["thrust_max"] = problem.thrust_max.tolist()
        out["warm_newton"] = self.warm_newton
        return out


PLANNERS: BoundedCache[Planner] = BoundedCache(8)
"""The planners :func:`plan` built, by model and options: at most 8, least recently used out."""


def planner_for(model: VehicleModel, **options: Any) -> Planner:
    """The planner :func:`plan` uses for ``model`` and ``options``, from :data:`PLANNERS`.

    Built (and kept) on the first request of a model and options; the
    same object afterwards, while it is among the 8 most recently used.

    Parameters
    ----------
    model : VehicleModel
    **options
        Keyword arguments of :class:`Planner`.

    Returns
    -------
    Planner

    Raises
    ------
    InputError
        On a bad model or option, named.
    """
    check_instance("model", model, VehicleModel, "build one with build_model")
    opts = PlanOptions(**options)
    return PLANNERS.get((id(model), opts), lambda: Planner.from_options(model, opts))


def plan(
    model: VehicleModel,
    target: Any,
    x0: Any = None,
    *,
    obstacles: Any = (),
    waypoints: Any = (),
    waypoint_times: Sequence[float] = (),
    warm_start: PlanResult | None = None,
    params: VehicleParams | Any = None,
    current: Any = None,
    start: Any = UNSET,
    **options: Any,
) -> PlanResult:
    """Plan a manoeuvre from ``x0`` to ``target``: see :class:`Planner` and :meth:`Planner.solve`.

    The planner for a given model and structure (options, number of
    obstacles and waypoints) is built once and kept in the bounded cache
    :data:`PLANNERS` (the 8 most recently used, :func:`planner_for`), so
    asking ten targets in a row, or ten vehicles of the model's structure
    (``params=``) or currents, pays one build.  Hold a :class:`Planner` to
    keep one for longer.

    Parameters
    ----------
    model : VehicleModel
    target : 6 floats
        Target pose [x, y, z, phi, theta, psi] (m, rad).
    x0 : 6 or 12 floats, optional
        Start: a pose at rest or a full state (m, rad, m/s, rad/s); at rest
        at the origin by default.
    obstacles : sequence of (x, y, z, r), optional
        Spheres to keep clear of (m); their number is part of the structure.
    waypoints : sequence of (x, y, z), optional
        Positions to pass (m), at ``waypoint_times``.
    waypoint_times : sequence of float, optional
        Fractions of T in (0, 1), one per waypoint.
    warm_start : PlanResult, optional
        A previous plan of the same structure to start from.
    params : VehicleParams or array of shape (p size,), optional
        Another vehicle of ``model``'s structure, or its parameter vector
        ``p``: the same planner re-solves for it (see :meth:`Planner.solve`).
    current : 3 floats, optional
        The current, NED (m/s), in place of the vehicle's.
    start : optional
        Deprecated name of ``x0``.
    **options
        Keyword arguments of :class:`Planner`.

    Returns
    -------
    PlanResult
    """
    x0 = resolve_x0(x0, start)
    try:
        count = np.asarray(obstacles, dtype=float).size
    except (TypeError, ValueError):  # numpy's refusal of this one argument, named
        raise InputError("obstacles", f"must be (x, y, z, r) each (m), got {obstacles!r}") from None
    if count % 4:
        raise InputError("obstacles", f"must be (x, y, z, r) each (m), got {count} values")
    planner = planner_for(model, obstacles=count // 4, waypoints=tuple(waypoint_times), **options)
    return planner.solve(target, x0, obstacles=obstacles, waypoints=waypoints,
                         warm_start=warm_start, params=params, current=current)  # fmt: skip
