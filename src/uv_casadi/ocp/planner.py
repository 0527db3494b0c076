"""Optimal manoeuvres: thrust profiles that take the vehicle to a target pose.

Direct multiple shooting over the model's RK4 step (``substeps`` RK4 steps
per interval, thrust piecewise constant on the intervals), solved with
IPOPT (default) or FATROP.  The problem is built once per structure (number
of intervals, obstacles, waypoints, objective, free or fixed time) as a
CasADi ``nlpsol`` with the start, target, obstacle centres and waypoints as
parameters, so a :class:`Planner` re-solves for new data without a rebuild
and can warm-start from a previous plan.

The decision vector is laid out stage by stage, ``[x0, u0, x1, u1, ...,
xN]`` (then T with free time), and each stage's constraints follow its
shooting gap ``x_{k+1} - F(x_k, u_k)``: the layout FATROP's structure
detection needs.  With ``compiled=True`` the NLP's functions and
derivatives are generated as C and compiled once, cached on disk
(:func:`uv_casadi.compiled.compile_nlp`).

The planner works in the 12-state Euler form of the model (its Euler twin,
as :func:`uv_casadi.linearize.linearize`), with |theta| kept below 85 deg,
where eq. 6 is well conditioned; the plan's thrusts re-simulate in any
kinematics.

Requests that cannot be met are refused before solving, with the reason,
where the physics allows a quick check (see :meth:`Planner.check`).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..caching import BoundedCache
from ..errors import CompilationError, CompilerWarning, InfeasibleRequestError, InputError
from ..model.kinematics import GUESS_PITCH_LIMIT, PLAN_PITCH_LIMIT, rotation_matrices
from ..model.vehicle import VehicleModel
from ..simulation.compiled import compile_nlp
from ..simulation.integrators import make_step
from ..simulation.results import Trajectory, wrap_angle
from .corrector import NewtonCorrector

__all__ = ["PITCH_LIMIT", "PLANNERS", "InfeasibleRequestError", "PlanResult", "Planner", "plan"]

PITCH_LIMIT = PLAN_PITCH_LIMIT
"""|theta| bound of the planner's Euler-angle transcription (from the kinematics module)."""

EXPAND_LIMIT = 150_000
"""The NLP is expanded to SX when its RK4 steps total fewer instructions than this."""


@dataclass
class PlanResult:
    """A solved (or failed) plan.

    Attributes
    ----------
    trajectory : Trajectory
        States on the grid and the thrust profile (zero-order hold).
    success : bool
        The solver converged (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``)
        and the constraints hold to ``tolerance``.
    status : str
        The solver's return status (``Solve_Succeeded`` for the Newton corrector).
    iterations : int
    cost : float
        Objective (N^2 s for energy, s for time).
    solve_time : float
        Wall time of the solver call (s).
    max_violation : float
        Largest constraint violation at the returned point.
    t_final : float
        Duration (s) (optimised when the time is free).
    message : str
        In words: what happened.
    method : str
        What found it: ``ipopt``, ``fatrop``, or ``newton`` (a warm re-solve
        by the Newton corrector, :mod:`uv_casadi.corrector`).
    """

    trajectory: Trajectory
    success: bool
    status: str
    iterations: int
    cost: float
    solve_time: float
    max_violation: float
    t_final: float
    message: str
    method: str = ""
    _warm: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "success": self.success,
            "status": self.status,
            "iterations": self.iterations,
            "cost": self.cost,
            "solve_time_s": self.solve_time,
            "max_violation": self.max_violation,
            "t_final": self.t_final,
            "message": self.message,
            "method": self.method,
        }


def _vec(name: str, value: Any, n: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {n} numbers, got {value!r}") from None
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be {n} finite numbers, got {value!r}")
    return arr


def _start_state(start: Any) -> np.ndarray:
    if start is None:
        return np.zeros(12)
    arr = np.asarray(start, dtype=float).reshape(-1)
    if arr.size == 6:
        arr = np.concatenate([arr, np.zeros(6)])
    return _vec("start", arr, 12)


class Planner:
    """A multiple-shooting NLP for one problem structure, re-solvable.

    Parameters
    ----------
    model : VehicleModel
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
    thrust_min, thrust_max : float or 4 floats
        Thrust bounds (N), default -40 and 40; 0..40 is one-way thrust.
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
        :mod:`uv_casadi.compiled`): later planners with the same structure,
        in any process, load it in milliseconds.  Falls back to CasADi's
        interpreter with a :class:`~uv_casadi.errors.CompilerWarning` where no
        compiler works.
    warm_newton : bool
        Warm re-solves (``solve(..., warm_start=plan)``) first try the Newton
        corrector (:mod:`uv_casadi.corrector`): Newton's method on the KKT
        conditions with the previous plan's active set, a banded solve per
        step.  Its result is kept only if it is a KKT point of the whole
        problem (every constraint and bound holds, every active multiplier
        has the right sign); otherwise the warm-started solver takes over.
        Fixed time only (a free duration couples every stage).  Default True.
    solver_options : dict
        Passed to the solver (e.g. ``{"ipopt.max_iter": 300}``).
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
        if not isinstance(model, VehicleModel):
            raise InputError(f"model must be a VehicleModel, got {type(model).__name__}")
        if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 2:
            raise InputError(f"intervals must be an integer >= 2, got {intervals!r}")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise InputError(f"substeps must be a positive integer, got {substeps!r}")
        if objective not in ("energy", "time"):
            raise InputError(f"objective must be 'energy' or 'time', got {objective!r}")
        if solver not in ("ipopt", "fatrop"):
            raise InputError(f"solver must be 'ipopt' or 'fatrop', got {solver!r}")
        if solver == "fatrop" and (free_time or rate_max is not None):
            raise InputError(
                "solver: 'fatrop' needs the problem stage by stage, so fixed time and no "
                "rate_max (a free duration and a rate bound couple the stages); use 'ipopt'"
            )
        if not isinstance(compiled, bool):
            raise InputError(f"compiled must be True or False, got {compiled!r}")
        if not isinstance(warm_newton, bool):
            raise InputError(f"warm_newton must be True or False, got {warm_newton!r}")
        if objective == "time" and not free_time:
            raise InputError("objective: 'time' needs free_time=True")
        if free_time and objective == "energy" and not time_weight > 0:
            raise InputError(
                "time_weight: with free time and the energy objective it must be positive "
                "(without it the cheapest plan takes for ever)"
            )
        t_final = float(t_final)
        if not math.isfinite(t_final) or t_final <= 0:
            raise InputError(f"t_final must be a positive number of seconds, got {t_final!r}")
        lo_t, hi_t = (float(v) for v in t_bounds)
        if not (0 < lo_t < hi_t):
            raise InputError(f"t_bounds must satisfy 0 < min < max, got {t_bounds!r}")
        self.model = model
        self.lin = model.with_kinematics("euler")
        n_thr = model.n_thrusters
        self.f_min = _vec("thrust_min", np.broadcast_to(thrust_min, (n_thr,)), n_thr)
        self.f_max = _vec("thrust_max", np.broadcast_to(thrust_max, (n_thr,)), n_thr)
        if np.any(self.f_min > self.f_max):
            raise InputError(
                f"thrust_min must not exceed thrust_max, got {self.f_min} and {self.f_max}"
            )
        if rate_max is not None and not (math.isfinite(rate_max) and rate_max > 0):
            raise InputError(f"rate_max must be a positive number (N/s), got {rate_max!r}")
        if depth_window is not None:
            zl, zh = (float(v) for v in depth_window)
            if not zl < zh:
                raise InputError(
                    f"depth_window must be (z_min, z_max) with z_min < z_max, got {depth_window!r}"
                )
            depth_window = (zl, zh)
        wps = tuple(float(w) for w in waypoints)
        if any(not 0 < w < 1 for w in wps):
            raise InputError(f"waypoints must be fractions of T in (0, 1), got {list(waypoints)}")
        stages = [round(w * intervals) for w in wps]
        if any(not 0 < k < intervals for k in stages) or len(set(stages)) < len(stages):
            raise InputError(
                f"waypoints: each must fall on its own grid point strictly inside the plan; "
                f"fractions {list(wps)} fall on points {stages} of 0..{intervals} "
                "(use more intervals or spread them out)"
            )
        self.intervals = intervals
        self.t_final = t_final
        self.free_time = free_time
        self.objective = objective
        self.time_weight = float(time_weight)
        self.t_bounds = (lo_t, hi_t)
        self.substeps = substeps
        self.rate_max = rate_max
        self.depth_window = depth_window
        self.n_obstacles = int(obstacles)
        self.clearance = float(clearance)
        self.waypoint_fractions = wps
        self.target_tolerance = (float(target_tolerance[0]), float(target_tolerance[1]))
        self.end_speed_tolerance = float(end_speed_tolerance)
        self.end_velocity = (
            np.zeros(6) if end_velocity is None else _vec("end_velocity", end_velocity, 6)
        )
        self.solver_name = solver
        self.compiled = compiled
        self.solver_options = dict(solver_options or {})
        self.warm_newton = warm_newton and not free_time
        self._corrector: NewtonCorrector | None = None
        self._no_corrector = False
        self.compiled_library: str | None = None
        self.solver: Any = None  # built on the first solve that passes the checks

    # -- construction -----------------------------------------------------------
    def build(self) -> None:
        """Build the NLP and its solver (once; :meth:`solve` calls it when needed)."""
        if self.solver is None:
            self._build()

    def _build(self) -> None:
        lin = self.lin
        n, m, N = 12, lin.n_thrusters, self.intervals
        if lin.n_states != 12:
            raise InputError("model: the planner does not support a thruster lag (extra states)")
        step = make_step(lin, "rk4")
        x = ca.SX.sym("x", n)
        u = ca.SX.sym("u", m)
        # with fixed time the step length is a constant of the graph, so no
        # derivative is taken with respect to it
        h = ca.SX.sym("h") if self.free_time else ca.SX(self.t_final / N)
        args, names = ([x, u, h], ["state", "thrust", "h"]) if self.free_time else (
            [x, u], ["state", "thrust"])  # fmt: skip
        one = ca.Function("substep", args, [step(x, u, h / self.substeps)[0]], names, ["next"])
        if self.compiled and self.substeps > 1:
            # the substeps are calls of one step: the generated code holds the
            # derivatives of one step, whatever the number of sub-steps
            margs = [ca.MX.sym("x", n), ca.MX.sym("u", m)]
            margs += [ca.MX.sym("h")] if self.free_time else []
            xk_m = margs[0]
            for _ in range(self.substeps):
                xk_m = one(xk_m, *margs[1:])
            interval = ca.Function("interval", margs, [xk_m], names, ["next"])
        else:
            xk = x
            for _ in range(self.substeps):
                xk = one(xk, *args[1:])
            interval = ca.Function("interval", args, [xk], names, ["next"])
        n_instructions = one.n_instructions() * self.substeps
        self.interval = interval

        # decision variables stage by stage, [x0, u0, x1, u1, ..., x_N (, T)]:
        # the order FATROP's structure detection needs (IPOPT does not mind)
        stage = n + m
        n_w = stage * N + n + (1 if self.free_time else 0)
        W = ca.MX.sym("w", n_w)
        XU = ca.reshape(W[: stage * N], stage, N)
        X = ca.horzcat(XU[:n, :], W[stage * N : stage * N + n])
        U = XU[n:, :]
        T = W[n_w - 1] if self.free_time else None
        n_p = 12 + 6 + 4 * self.n_obstacles + 3 * len(self.waypoint_fractions)
        P = ca.MX.sym("P", n_p)
        start, target = P[0:12], P[12:18]
        t_total = T if T is not None else self.t_final
        hk = t_total / N

        # constraints in stage order, [gap_0, stage-0 constraints, gap_1, ..., stage N],
        # as FATROP needs; rows repeated at every stage are stacked as matrices
        # (one column per stage) so the graph, and its generated code, stay small
        per_stage = [X[:, :-1], U] + ([ca.repmat(hk, 1, N)] if self.free_time else [])
        rows: list[tuple[Any, Any, Any]] = [(X[:, 1:] - interval.map(N)(*per_stage), 0.0, 0.0)]
        extras: dict[int, list[tuple[Any, Any, Any]]] = {0: [(X[:, 0] - start, 0.0, 0.0)], N: []}
        off = 18
        hull = self.lin.params.hull_radius + self.clearance
        for _ in range(self.n_obstacles):
            centre, radius = P[off : off + 3], P[off + 3]
            d2 = ca.sum1((X[0:3, :] - ca.repmat(centre, 1, N + 1)) ** 2) - (radius + hull) ** 2
            rows.append((d2[:, :N], 0.0, ca.inf))
            extras[N].append((d2[:, N], 0.0, ca.inf))
            off += 4
        for frac in self.waypoint_fractions:
            k = round(frac * N)
            extras.setdefault(k, []).append((X[0:3, k] - P[off : off + 3], 0.0, 0.0))
            off += 3
        pos_tol, att_tol = self.target_tolerance
        v_tol = self.end_speed_tolerance
        extras[N] += [
            (X[0:3, N] - target[0:3], -pos_tol, pos_tol),
            (X[3:6, N] - target[3:6], -att_tol, att_tol),
            (X[6:12, N] - ca.DM(self.end_velocity), -v_tol, v_tol),
        ]
        tail: list[tuple[Any, Any, Any]] = []
        if self.rate_max is not None:  # couples neighbouring stages: IPOPT only
            du = U[:, 1:] - U[:, :-1]
            tail.append((du - self.rate_max * ca.repmat(hk, m, N - 1), -ca.inf, 0.0))
            tail.append((du + self.rate_max * ca.repmat(hk, m, N - 1), 0.0, ca.inf))

        stacked = ca.vertcat(*(r[0] for r in rows))
        lo_col = np.concatenate([np.broadcast_to(r[1], (r[0].size1(),)) for r in rows])
        hi_col = np.concatenate([np.broadcast_to(r[2], (r[0].size1(),)) for r in rows])
        parts: list[tuple[Any, Any, Any]] = []
        first = 0
        ends = sorted(j for j in extras if j < N)
        ends += [] if ends[-1] == N - 1 else [N - 1]
        for k in ends:  # the rows of stages first..k, then the extra constraints of stage k
            n_k = k + 1 - first
            parts.append((stacked[:, first : k + 1], np.tile(lo_col, n_k), np.tile(hi_col, n_k)))
            parts += extras.get(k, [])
            first = k + 1
        parts += extras[N] + tail

        g, lbg, ubg = [], [], []
        for expr, lo, hi in parts:
            size = int(expr.numel())
            g.append(ca.vec(expr))
            lbg.append(np.broadcast_to(lo, (size,)).astype(float))
            ubg.append(np.broadcast_to(hi, (size,)).astype(float))

        energy = ca.sumsqr(U) * hk
        if self.objective == "time":
            cost = T
        else:
            cost = energy + (self.time_weight * T if T is not None else 0)
        nlp = {"x": W, "f": cost, "g": ca.vertcat(*g), "p": P}
        self._lbg = np.concatenate(lbg)
        self._ubg = np.concatenate(ubg)
        opts: dict[str, Any] = {"print_time": False}
        if self.solver_name == "ipopt":
            opts.update({
                "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 1000,
                "ipopt.tol": 1e-8,
            })  # fmt: skip
        else:
            opts.update({
                "structure_detection": "auto", "equality": (self._lbg == self._ubg).tolist(),
                "fatrop.print_level": 0, "fatrop.max_iter": 1000,
            })  # fmt: skip
        opts.update(self.solver_options)
        # one SX graph evaluates about twice as fast as MX for a small NLP, but
        # expanding a large one (many steps of the full model) takes minutes
        expand = n_instructions * N < EXPAND_LIMIT
        self.solver = None
        if self.compiled:
            try:
                library = compile_nlp(nlp, self.solver_name, opts)
                try:
                    self.solver = ca.nlpsol("planner", self.solver_name, str(library), opts)
                except RuntimeError as exc:  # a library from elsewhere, damaged, or foreign
                    raise CompilationError(f"cannot load {library}: {exc}") from exc
                self.compiled_library = str(library)
            except CompilationError as exc:
                warnings.warn(
                    f"compiled: {exc}; solving with CasADi's interpreter instead",
                    CompilerWarning,
                    stacklevel=3,
                )
        if self.solver is None:
            opts["expand"] = expand
            self.solver = ca.nlpsol("planner", self.solver_name, nlp, opts)
        self._nlp, self._opts = nlp, opts
        self._warm_solver: Any = None
        self._corrector = None
        self._no_corrector = False  # set when this NLP cannot have one
        self._g_fn = ca.Function("constraints", [W, P], [nlp["g"]])
        self._energy_fn = ca.Function("energy", [W, P], [energy])
        self.n_w = n_w
        self.n_p = n_p
        # variable bounds
        lbx = np.full((N + 1, n), -np.inf)
        ubx = np.full((N + 1, n), np.inf)
        lbx[:, 4], ubx[:, 4] = -PITCH_LIMIT, PITCH_LIMIT
        if self.depth_window is not None:
            lbx[:, 2], ubx[:, 2] = self.depth_window
        lbu = np.tile(self.f_min, (N, 1))
        ubu = np.tile(self.f_max, (N, 1))
        t_bounds = self.t_bounds if self.free_time else (self.t_final, self.t_final)
        self._lbx = self._pack(lbx, lbu, t_bounds[0])
        self._ubx = self._pack(ubx, ubu, t_bounds[1])

    def _pack(self, X: np.ndarray, U: np.ndarray, T: float) -> np.ndarray:
        """Decision vector [x0, u0, ..., x_N (, T)] from X (N+1, 12) and U (N, m)."""
        N = self.intervals
        parts = [np.hstack([X[:N], U]).ravel(), X[N]]
        if self.free_time:
            parts.append(np.array([T]))
        return np.concatenate(parts)

    def _unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """States X (N+1, 12), thrusts U (N, m) and duration T of a decision vector."""
        N, n, m = self.intervals, 12, self.lin.n_thrusters
        XU = w[: (n + m) * N].reshape(N, n + m)
        X = np.vstack([XU[:, :n], w[(n + m) * N : (n + m) * N + n]])
        T = float(w[-1]) if self.free_time else self.t_final
        return X, XU[:, n:].copy(), T

    # -- checks -----------------------------------------------------------------
    def check(
        self,
        start: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        waypoints: np.ndarray,
    ) -> None:
        """Refuse, with the reason, what the vehicle can never do (before solving).

        Raises
        ------
        InfeasibleRequestError
        """
        p = self.lin.params
        terms = set(self.lin.terms)
        dist = float(np.linalg.norm(target[0:3] - start[0:3]))
        t_max = self.t_bounds[1] if self.free_time else self.t_final
        at_rest = np.allclose(start[6:], 0) and np.allclose(self.end_velocity, 0)
        # surge speed of a drag-free, Coriolis-free, neutral vehicle can only grow
        # with one-way thrust: u' = sum(f) / m >= 0
        monotone = (
            not ({"damping", "coriolis", "added_mass", "current"} & terms)
            and np.all(self.f_min >= 0)
            and (("restoring" not in terms) or p.weight == p.buoyancy_force)
        )
        if monotone and at_rest:
            tol = self.end_speed_tolerance
            turn = float(np.max(np.abs(wrap_angle(target[3:6] - start[3:6]))))
            if tol == 0 and (dist > self.target_tolerance[0] or turn > self.target_tolerance[1]):
                raise InfeasibleRequestError(
                    f"with one-way thrust (all f >= {self.f_min.min():g} N) and no drag "
                    f"({self.lin.name} model) the surge speed can only grow: any thrust, "
                    "even to turn, leaves the vehicle moving, so it cannot end at rest "
                    "anywhere but where it started. Allow reverse thrust, an end-speed "
                    "tolerance, or use the full model"
                )
            if dist > tol * t_max + self.target_tolerance[0]:
                raise InfeasibleRequestError(
                    f"with one-way thrust (all f >= {self.f_min.min():g} N) and no drag "
                    f"({self.lin.name} model) the surge speed can only grow, so to end "
                    f"below {tol:g} m/s the vehicle must never go faster: it covers at most "
                    f"{tol * t_max:.3g} m in {t_max:g} s, not the {dist:.3g} m asked"
                )
        # how far can it go at all? bang-bang surge from rest to rest, no drag
        f_total = float(np.sum(np.maximum(np.abs(self.f_min), np.abs(self.f_max))))
        if at_rest and f_total > 0:
            reach = f_total / p.mass * t_max**2 / 4
            if dist > reach:
                raise InfeasibleRequestError(
                    f"too far: {dist:.3g} m from rest to rest in {t_max:g} s needs more than "
                    f"the {f_total:g} N of total thrust can give (at most {reach:.3g} m "
                    "even without drag)"
                )
        if self.depth_window is not None:
            zl, zh = self.depth_window
            named = [("start", start[2]), ("target", target[2])]
            named += [(f"waypoint {i + 1}", w[2]) for i, w in enumerate(waypoints.reshape(-1, 3))]
            for name, z in named:
                if not zl <= z <= zh:
                    raise InfeasibleRequestError(
                        f"the {name} depth {z:g} m is outside the depth window [{zl:g}, {zh:g}] m"
                    )
        hull = p.hull_radius + self.clearance
        for i, ob in enumerate(obstacles.reshape(-1, 4)):
            points = [("start", start[0:3]), ("target", target[0:3])]
            points += [(f"waypoint {j + 1}", w) for j, w in enumerate(waypoints.reshape(-1, 3))]
            for name, pt in points:
                if np.linalg.norm(pt - ob[:3]) < ob[3] + hull:
                    raise InfeasibleRequestError(
                        f"the {name} lies within obstacle {i + 1} (centre {ob[:3].tolist()}, "
                        f"radius {ob[3]:g} m, plus {hull:g} m of hull and clearance)"
                    )
        if abs(target[4]) >= PITCH_LIMIT or abs(start[4]) >= PITCH_LIMIT:
            raise InfeasibleRequestError(
                f"pitch targets beyond {math.degrees(PITCH_LIMIT):g} deg are outside the "
                "planner's Euler-angle range"
            )

    # -- guess ------------------------------------------------------------------
    def initial_guess(
        self, start: np.ndarray, target: np.ndarray, obstacles: np.ndarray | None = None
    ) -> np.ndarray:
        """A kinematically sensible path: turn towards the target, go, turn to its attitude.

        Positions move along the straight line with a smooth (cubic) speed
        profile; the heading first turns to the line's bearing (or its
        reverse, when going backwards is the shorter turn and thrust is
        reversible), holds it, then turns to the target heading; pitch does
        the same with the line's elevation, capped at 60 deg.  Body
        velocities follow from the path; thrusts start at zero.
        """
        N = self.intervals
        T = self.t_final
        s = np.linspace(0.0, 1.0, N + 1)
        blend = 3 * s**2 - 2 * s**3  # smooth start and stop
        dblend = (6 * s - 6 * s**2) / T
        d = target[0:3] - start[0:3]
        dist = float(np.linalg.norm(d))
        pos = start[0:3][None, :] + blend[:, None] * d[None, :]
        pos = self._detour(pos, d, obstacles)
        vel = np.gradient(pos, T / N, axis=0)
        vel[0] = dblend[0] * d
        psi0, psi1 = float(start[5]), float(target[5])
        th0, th1 = float(start[4]), float(target[4])
        if dist > 1e-9:
            bearing = math.atan2(d[1], d[0])
            elevation = -math.atan2(d[2], math.hypot(d[0], d[1]))
            reverse = bool(np.all(self.f_min < 0)) and abs(
                float(wrap_angle(bearing + math.pi - psi0))
            ) < abs(float(wrap_angle(bearing - psi0)))
            if reverse:
                bearing += math.pi
                elevation = -elevation
            horizontal = math.hypot(d[0], d[1]) > 1e-9
            psi_mid = psi0 + float(wrap_angle(bearing - psi0)) if horizontal else psi0
            th_mid = float(np.clip(elevation, -GUESS_PITCH_LIMIT, GUESS_PITCH_LIMIT))
        else:
            psi_mid, th_mid = psi0, th0
        psi1 = psi_mid + float(wrap_angle(psi1 - psi_mid))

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
        phi = start[3] + s * (target[3] - start[3])
        x = np.zeros((12, N + 1))
        x[0:3] = pos.T
        x[3], x[4], x[5] = phi, theta, psi

        rot = rotation_matrices(np.column_stack([phi, theta, psi]))
        body = np.einsum("nji,nj->ni", rot, vel)
        x[6] = body[:, 0]  # the vehicle moves along its axis: v, w are left to the solver
        x[10] = np.gradient(theta, T / N)
        x[11] = np.gradient(psi, T / N)
        x[:, 0] = start
        # thrusts: zero, moved inside the bounds (a one-way thruster starts at 5 % of its range)
        f_guess = np.clip(0.0, self.f_min + 0.05 * (self.f_max - self.f_min),
                          self.f_max - 0.05 * (self.f_max - self.f_min))  # fmt: skip
        f_guess = np.where((self.f_min < 0) & (self.f_max > 0), 0.0, f_guess)
        return self._pack(x.T, np.tile(f_guess, (N, 1)), T)

    def _detour(self, pos: np.ndarray, d: np.ndarray, obstacles: np.ndarray | None) -> np.ndarray:
        """Push guessed points out of the obstacles, sideways to the straight line."""
        if obstacles is None or obstacles.size == 0:
            return pos
        out = pos.copy()
        line = d / (np.linalg.norm(d) or 1.0)
        side = np.cross(line, [0.0, 0.0, 1.0])
        if np.linalg.norm(side) < 1e-9:
            side = np.array([0.0, 1.0, 0.0])
        side /= np.linalg.norm(side)
        hull = self.lin.params.hull_radius + self.clearance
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

    # -- solve ------------------------------------------------------------------
    def solve(
        self,
        target: Any,
        start: Any = None,
        *,
        obstacles: Any = (),
        waypoints: Any = (),
        warm_start: PlanResult | None = None,
        check: bool = True,
    ) -> PlanResult:
        """Plan from ``start`` to ``target``.

        Parameters
        ----------
        target : 6 floats
            Target pose [x, y, z, phi, theta, psi] (m, rad); the yaw is taken
            modulo 2 pi (the turn nearest the start heading is aimed at).
        start : 6 or 12 floats, optional
            A pose at rest, or a full state [eta; nu].  Default: at rest at
            the origin.
        obstacles : sequence of (x, y, z, r), optional
            Exactly as many spheres as the planner was built for (m).
        waypoints : sequence of (x, y, z), optional
            One position per waypoint fraction given at construction (m).
        warm_start : PlanResult, optional
            Start IPOPT from this plan's solution (and multipliers).
        check : bool
            Run :meth:`check` first (default).

        Raises
        ------
        InputError
            On malformed arguments.
        InfeasibleRequestError
            When :meth:`check` refuses the request.
        """
        x0 = _start_state(start)
        tgt = _vec("target", target, 6).copy()
        tgt[3:6] = wrap_angle(tgt[3:6])
        tgt[5] = x0[5] + float(wrap_angle(tgt[5] - x0[5]))  # yaw modulo 2 pi
        obs = np.asarray(obstacles, dtype=float).reshape(-1)
        if obs.size != 4 * self.n_obstacles or not np.all(np.isfinite(obs)):
            raise InputError(
                f"obstacles: the planner was built for {self.n_obstacles} obstacles "
                f"(x, y, z, r each), got {obs.size} values"
            )
        if np.any(obs.reshape(-1, 4)[:, 3] <= 0) if obs.size else False:
            raise InputError("obstacles: radii must be positive")
        wps = np.asarray(waypoints, dtype=float).reshape(-1)
        if wps.size != 3 * len(self.waypoint_fractions) or not np.all(np.isfinite(wps)):
            raise InputError(
                f"waypoints: the planner was built for {len(self.waypoint_fractions)} "
                f"waypoints (x, y, z each), got {wps.size} values"
            )
        if check:
            self.check(x0, tgt, obs, wps)
        self.build()
        params = np.concatenate([x0, tgt, obs, wps])
        args: dict[str, Any] = {
            "p": params, "lbx": self._lbx, "ubx": self._ubx, "lbg": self._lbg, "ubg": self._ubg,
        }  # fmt: skip
        warm = warm_start is not None and warm_start._warm.get("x") is not None
        if warm:
            assert warm_start is not None
            if (
                warm_start._warm["x"].size != self.n_w
                or warm_start._warm["lam_g"].size != self._lbg.size
            ):
                raise InputError("warm_start: that plan has another problem structure")
            args["x0"] = self._shifted(warm_start, x0, tgt)
            args["lam_x0"] = warm_start._warm["lam_x"]
            args["lam_g0"] = warm_start._warm["lam_g"]
        else:
            args["x0"] = self.initial_guess(x0, tgt, obs)
        t0 = time.perf_counter()
        newton = None
        sol: dict[str, Any]
        use_newton = warm and self.warm_newton and not self._no_corrector
        corrector = self._newton() if use_newton else None
        if corrector is not None and warm_start is not None:
            memo = warm_start._warm
            previous = (memo["x"], memo["g"]) if "g" in memo else None
            newton = corrector.solve(
                args["x0"], args["lam_g0"], args["lam_x0"], params, previous=previous
            )
        if newton is not None and newton.success:
            sol = {"x": newton.w, "f": newton.cost, "lam_x": newton.lam_x, "lam_g": newton.lam_g}
            stats: dict[str, Any] = {"iter_count": newton.iterations}
            method = "newton"
        else:
            # the warm-start solver is built on first need (not when Newton succeeds),
            # and its construction is not part of the solve time
            t_build = time.perf_counter()
            solver = self._warm() if warm else self.solver
            t0 += time.perf_counter() - t_build
            sol = solver(**args)
            stats = solver.stats()
            method = self.solver_name
        elapsed = time.perf_counter() - t0
        if method == "newton":
            status = "Solve_Succeeded"  # only a verified KKT point is returned by it
        elif self.solver_name == "ipopt":
            status = str(stats.get("return_status", "unknown"))
        elif stats.get("success"):
            status = "Solve_Succeeded"
        else:
            status = (
                f"fatrop return status {stats.get('return_status')} "
                f"({stats.get('unified_return_status', 'unknown')})"
            )
        w = np.asarray(sol["x"]).ravel()
        g = np.asarray(self._g_fn(w, params)).ravel()
        viol = float(
            max(
                np.max(np.maximum(self._lbg - g, 0.0), initial=0.0),
                np.max(np.maximum(g - self._ubg, 0.0), initial=0.0),
                np.max(np.maximum(self._lbx - w, 0.0), initial=0.0),
                np.max(np.maximum(w - self._ubx, 0.0), initial=0.0),
            )
        )
        converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        success = bool(converged and viol < 1e-6)
        N = self.intervals
        X, U, T = self._unpack(w)
        t = np.linspace(0.0, T, N + 1)
        thrust = np.vstack([U, U[-1:]])
        if success and method == "newton":
            message = f"Newton corrector converged in {int(stats['iter_count'])} steps"
        elif success:
            message = f"converged in {int(stats.get('iter_count', 0))} iterations"
            if newton is not None:
                message += f" (after the Newton corrector gave up: {newton.reason})"
        elif status == "Infeasible_Problem_Detected":
            message = (
                "infeasible: IPOPT found no thrust profile within the bounds that reaches the "
                "target in the time allowed (too far or too fast for the thrust, or blocked)"
            ) + self._one_way_reason()
        else:
            message = (
                f"not converged: {self.solver_name.upper()} status {status}, "
                f"constraint violation {viol:.2e}"
            )
        traj = Trajectory(
            t=t,
            state=X,
            thrust=thrust,
            meta={
                "model": self.model.describe(),
                "params": self.model.params_dict(),
                "planner": self.describe(),
                "solver": {
                    "method": method,
                    "status": status,
                    "iterations": int(stats.get("iter_count", 0)),
                    "newton": None if newton is None else newton.reason or "converged",
                },
            },
        )
        return PlanResult(
            trajectory=traj,
            success=success,
            status=status,
            iterations=int(stats.get("iter_count", 0)),
            cost=float(sol["f"]),
            solve_time=elapsed,
            max_violation=viol,
            t_final=T,
            message=message,
            method=method,
            _warm={
                "x": w,
                "lam_x": np.asarray(sol["lam_x"]).ravel(),
                "lam_g": np.asarray(sol["lam_g"]).ravel(),
                "g": g,
                "target": tgt,
            },
        )

    def _one_way_reason(self) -> str:
        """Why one-way thrust makes a manoeuvre hard, with this vehicle's numbers ('' if not)."""
        if np.any(self.f_min < 0):
            return ""
        p = self.lin.params
        text = (
            "; with one-way thrust every moment to pitch or turn comes with forward thrust, "
            "and nothing but drag slows the vehicle down"
        )
        if "damping" in self.lin.terms and p.cd_axial > 0:
            inertia = self.lin.mass_matrix[0, 0]
            drag = p.axial_drag_coefficient
            v_end = self.end_speed_tolerance + abs(float(self.end_velocity[0]))
            if 0 < v_end < 1:
                coast = inertia / drag * math.log(1.0 / v_end)
                text += (
                    f" (coasting from 1 m/s down to {v_end:g} m/s takes {coast:.1f} m), so "
                    "a depth or heading change close ahead, or a turn on the spot, may be "
                    "out of reach"
                )
        return text + ": allow reverse thrust, more room or time, or a larger end-speed tolerance"

    def _shifted(self, previous: PlanResult, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The previous solution, its states moved smoothly to the new start and target."""
        X, U, T = self._unpack(previous._warm["x"])
        N = self.intervals
        old_start, old_target = X[0].copy(), previous._warm["target"]
        s = np.linspace(0.0, 1.0, N + 1)[:, None]
        blend = 3 * s**2 - 2 * s**3
        X[:, :6] += (1 - blend) * (start[:6] - old_start[:6]) + blend * (target - old_target)
        X[:, 6:] += (1 - blend) * (start[6:] - old_start[6:])
        return self._pack(X, U, T)

    def _newton(self) -> NewtonCorrector | None:
        """The Newton corrector on this NLP's exact derivatives (built once; None if unusable)."""
        if self._corrector is None:
            try:
                if self.compiled_library:
                    fns = [ca.external(name, self.compiled_library)
                           for name in ("nlp_grad", "nlp_jac_g", "nlp_hess_l")]  # fmt: skip
                else:
                    fns = [self.solver.get_function(name)
                           for name in ("nlp_grad", "nlp_jac_g", "nlp_hess_l")]  # fmt: skip
            except RuntimeError:  # e.g. a quasi-Newton IPOPT has no exact Hessian
                self._no_corrector = True
                return None
            N, stage_len = self.intervals, 12 + self.lin.n_thrusters
            stages = np.minimum(np.arange(self.n_w) // stage_len, N)
            self._corrector = NewtonCorrector.try_build(
                *fns, stages, self._lbg, self._ubg, self._lbx, self._ubx
            )
            self._no_corrector = self._corrector is None
        return self._corrector

    def _warm(self) -> Any:
        """The same NLP with the solver's warm-start options (built once, on first use).

        IPOPT restarts from the previous primal and dual point with a small
        barrier parameter; FATROP (no dual warm start) from the previous
        primal point with a small barrier parameter and bound push.
        """
        if self._warm_solver is None:
            opts = dict(self._opts)
            if self.solver_name == "ipopt":
                opts.update({
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.warm_start_bound_push": 1e-9,
                    "ipopt.warm_start_bound_frac": 1e-9,
                    "ipopt.warm_start_slack_bound_frac": 1e-9,
                    "ipopt.warm_start_slack_bound_push": 1e-9,
                    "ipopt.warm_start_mult_bound_push": 1e-9,
                    "ipopt.mu_init": 1e-5,
                })  # fmt: skip
            else:
                opts.update({"fatrop.mu_init": 1e-3, "fatrop.bound_push": 1e-6})
            opts.update(self.solver_options)
            source: Any = self.compiled_library or self._nlp
            if self.compiled_library:
                opts.pop("expand", None)
            self._warm_solver = ca.nlpsol("planner_warm", self.solver_name, source, opts)
        return self._warm_solver

    def resimulation_error(self, result: PlanResult, factor: int = 10) -> tuple[float, float]:
        """End error (m, rad) of the plan's thrusts re-simulated at a ``factor`` finer step.

        Uses the user's model (quaternion kinematics by default) and the compiled
        rollout; a large error means the plan's integration is too coarse for
        this model (an unstable hull amplifies it): raise ``substeps``.
        """
        from ..simulation.runner import simulate

        traj = result.trajectory
        h = float(traj.t[1] - traj.t[0])
        fine = simulate(self.model, np.repeat(traj.thrust[:-1], factor, axis=0), dt=h / factor,
                        x0=traj.state[0])  # fmt: skip
        end, want = fine.final_state, traj.state[-1]

        ra, rb = rotation_matrices(np.array([end[3:6], want[3:6]]))
        angle = float(np.arccos(np.clip((np.trace(ra.T @ rb) - 1) / 2, -1.0, 1.0)))
        return float(np.linalg.norm(end[:3] - want[:3])), angle

    def describe(self) -> dict[str, Any]:
        """JSON-ready description of the problem structure and options."""
        return {
            "intervals": self.intervals,
            "substeps": self.substeps,
            "t_final": self.t_final,
            "free_time": self.free_time,
            "objective": self.objective,
            "time_weight": self.time_weight,
            "thrust_min": self.f_min.tolist(),
            "thrust_max": self.f_max.tolist(),
            "rate_max": self.rate_max,
            "depth_window": self.depth_window,
            "obstacles": self.n_obstacles,
            "clearance": self.clearance,
            "waypoints": list(self.waypoint_fractions),
            "target_tolerance": list(self.target_tolerance),
            "end_speed_tolerance": self.end_speed_tolerance,
            "solver": self.solver_name,
            "compiled": self.compiled,
            "warm_newton": self.warm_newton,
            "solver_options": self.solver_options,
        }


PLANNERS: BoundedCache[Planner] = BoundedCache(8)
"""The planners :func:`plan` built, by model and problem structure: at most 8."""


def plan(
    model: VehicleModel,
    target: Any,
    start: Any = None,
    *,
    obstacles: Any = (),
    waypoints: Any = (),
    waypoint_times: Sequence[float] = (),
    warm_start: PlanResult | None = None,
    **options: Any,
) -> PlanResult:
    """Plan a manoeuvre from ``start`` to ``target``: see :class:`Planner`.

    The planner for a given model and structure (options, number of
    obstacles and waypoints) is built once and kept in the bounded cache
    :data:`PLANNERS` (the 8 most recently used), so asking ten targets in a
    row pays one build.  Hold a :class:`Planner` to keep one for longer.
    """
    obs = np.asarray(obstacles, dtype=float).reshape(-1)
    if obs.size % 4:
        raise InputError(f"obstacles must be (x, y, z, r) each, got {obs.size} values")
    key = (id(model), len(obs) // 4, tuple(waypoint_times),
           tuple(sorted((k, repr(v)) for k, v in options.items())))  # fmt: skip
    planner = PLANNERS.get(
        key, lambda: Planner(model, obstacles=len(obs) // 4, waypoints=waypoint_times, **options)
    )
    return planner.solve(target, start, obstacles=obs, waypoints=waypoints, warm_start=warm_start)
