"""The multiple-shooting NLP of a planning problem: variables, bounds, constraints, objective.

Direct multiple shooting over the model's RK4 step (``substeps`` RK4 steps
per interval, thrust piecewise constant on the intervals).  The NLP's
parameters are the request's (start, target, obstacle centres and
waypoints, :attr:`uv_casadi.ocp.request.PlanRequest.parameters`) followed by
the vehicle's numbers ``p`` (:meth:`uv_casadi.VehicleParams.to_vector`, the
current among them), so one transcription serves every request and every
vehicle of its structure (:meth:`Transcription.parameters`).  The numbers
enter the dynamics once per NLP evaluation (``derive_numbers(p)``, then the
RK4 step on them, :func:`uv_casadi.simulation.integrators.numbers_step`) and
the obstacle rows through the hull radius; the NLP graph holds no number of
the vehicle, so its compiled code is the structure's.  Derivatives are
exact with respect to the decision variables, the only ones the solvers and
the Newton corrector take; the shooting steps declare the numbers
non-differentiable (``is_diff_in``), which makes the derivatives of the
unexpanded graph about a third cheaper, so the NLP's derivatives with
respect to its parameters are not available.  The thrust bounds
are the variables' bounds (:meth:`Transcription.variable_bounds`), set per
solve from the vehicle's saturation and the planner's limits.

The decision vector is laid out stage by stage, ``[x0, u0, x1, u1, ...,
xN]`` (then T with free time), and each stage's constraints follow its
shooting gap ``x_{k+1} - F(x_k, u_k)``: the layout FATROP's structure
detection needs, and the one that makes the KKT matrix banded for the
Newton corrector (:mod:`uv_casadi.ocp.corrector`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..simulation.integrators import numbers_step
from .problem import PITCH_LIMIT, PlanProblem
from .request import PlanRequest, request_size

__all__ = ["EXPAND_LIMIT", "Layout", "Transcription"]

EXPAND_LIMIT = 60_000
"""The NLP is expanded to SX when its RK4 steps total fewer instructions than this.

Expanded, a small NLP solves faster (the restoring model's 100 steps of 570
instructions: 0.13 s against 0.14 s unexpanded) but takes a second or more
to build, growing with the size (4 s for the full model's 60 steps of 2300
instructions, which then solve no faster than unexpanded, built in 0.2 s).
"""

N_STATES = 12
"""States per stage: [x, y, z, phi, theta, psi, u, v, w, p, q, r]."""


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Layout:
    """Where each state, thrust and the duration sit in the decision vector.

    Attributes
    ----------
    intervals : int
        N.
    n_thrusters : int
        m.
    free_time : bool
        The duration T is the last variable.
    t_final : float
        The duration (s) when it is fixed.
    """

    intervals: int
    n_thrusters: int
    free_time: bool
    t_final: float

    @classmethod
    def of(cls, problem: PlanProblem) -> Layout:
        """The layout of a problem's NLP (known without building it)."""
        opts = problem.options
        return cls(opts.intervals, problem.n_thrusters, opts.free_time, opts.t_final)

    @property
    def stage_length(self) -> int:
        """Variables per stage, 12 states and m thrusts."""
        return N_STATES + self.n_thrusters

    @property
    def n_w(self) -> int:
        """Length of the decision vector: N stages, the last states (and T)."""
        return self.stage_length * self.intervals + N_STATES + (1 if self.free_time else 0)

    @property
    def stage_of_variable(self) -> np.ndarray:
        """The stage (0..N) of each decision variable, shape (n_w,); T counts as stage N."""
        return np.minimum(np.arange(self.n_w) // self.stage_length, self.intervals)

    def pack(self, X: np.ndarray, U: np.ndarray, T: float) -> np.ndarray:
        """Decision vector [x0, u0, ..., x_N (, T)] from X (N+1, 12), U (N, m) and T (s)."""
        N = self.intervals
        parts = [np.hstack([X[:N], U]).ravel(), X[N]]
        if self.free_time:
            parts.append(np.array([T]))
        return np.concatenate(parts)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """States X (N+1, 12), thrusts U (N, m) and duration T (s) of a decision vector."""
        N, n, m = self.intervals, N_STATES, self.n_thrusters
        XU = w[: (n + m) * N].reshape(N, n + m)
        X = np.vstack([XU[:, :n], w[(n + m) * N : (n + m) * N + n]])
        T = float(w[-1]) if self.free_time else self.t_final
        return X, XU[:, n:].copy(), T


class Transcription:
    """The NLP of a :class:`~uv_casadi.ocp.problem.PlanProblem`, by multiple shooting.

    Building it makes the CasADi graph (a few hundred milliseconds for the
    full model's 100 intervals of 4 RK4 steps).

    Parameters
    ----------
    problem : PlanProblem

    Attributes
    ----------
    problem : PlanProblem
        The problem it was built for: its structure is every vehicle's, its
        vehicle gives the default bounds :attr:`lbx`, :attr:`ubx`.
    layout : Layout
    expand : bool
        Whether the NLP is small enough to expand to SX (faster to
        evaluate; expanding a large one takes minutes).
    n_p : int
        Length of the NLP's parameter vector, :attr:`n_request` + the size of ``p``.
    n_request : int
        Length of the request's part (:func:`uv_casadi.ocp.request.request_size`).
    """

    def __init__(self, problem: PlanProblem) -> None:
        opts = problem.options
        self.problem = problem
        self.layout = Layout.of(problem)
        model = problem.dynamics_model
        parametric = model.parametric
        n, m, N = N_STATES, model.n_thrusters, opts.intervals
        free_time, substeps = opts.free_time, opts.substeps
        step = numbers_step(model, "rk4")  # (state, thrust, dt, numbers)
        x = ca.SX.sym("x", n)
        u = ca.SX.sym("u", m)
        numbers = ca.SX.sym("numbers", step.size1_in(3))
        # with fixed time the step length is a constant of the graph, so no
        # derivative is taken with respect to it
        h = ca.SX.sym("h") if free_time else ca.SX(opts.t_final / N)
        args, names = ([x, u, h], ["state", "thrust", "h"]) if free_time else (
            [x, u], ["state", "thrust"])  # fmt: skip
        args, names = [*args, numbers], [*names, "numbers"]
        # no derivative is ever taken with respect to the numbers (the solvers and the
        # corrector differentiate in w only): without their seeds the derivatives of
        # the unexpanded graph (and its generated code) are about a third smaller
        no_p = {"is_diff_in": [True] * (len(args) - 1) + [False]}
        one = ca.Function("substep", args, [step(x, u, h / substeps, numbers)[0]], names,
                          ["next"], no_p)  # fmt: skip
        if opts.compiled and substeps > 1:
            # the substeps are calls of one step: the generated code holds the
            # derivatives of one step, whatever the number of sub-steps
            margs = [ca.MX.sym("x", n), ca.MX.sym("u", m)]
            margs += [ca.MX.sym("h")] if free_time else []
            margs += [ca.MX.sym("numbers", numbers.size1())]
            xk_m = margs[0]
            for _ in range(substeps):
                xk_m = one(xk_m, *margs[1:])
            interval = ca.Function("interval", margs, [xk_m], names, ["next"], no_p)
        else:
            xk = x
            for _ in range(substeps):
                xk = one(xk, *args[1:])
            interval = ca.Function("interval", args, [xk], names, ["next"], no_p)
        self.expand = one.n_instructions() * substeps * N < EXPAND_LIMIT

        # decision variables stage by stage, [x0, u0, x1, u1, ..., x_N (, T)]:
        # the order FATROP's structure detection needs (IPOPT does not mind)
        stage = n + m
        n_w = self.layout.n_w
        W = ca.MX.sym("w", n_w)
        XU = ca.reshape(W[: stage * N], stage, N)
        X = ca.horzcat(XU[:n, :], W[stage * N : stage * N + n])
        U = XU[n:, :]
        T = W[n_w - 1] if free_time else None
        # parameters: the request's, then the vehicle's numbers p
        n_request = request_size(opts)
        n_p = n_request + parametric.layout.size
        P = ca.MX.sym("P", n_p)
        start, target = P[0:12], P[12:18]
        vehicle = P[n_request:]
        t_total = T if T is not None else opts.t_final
        hk = t_total / N

        # constraints in stage order, [gap_0, stage-0 constraints, gap_1, ..., stage N],
        # as FATROP needs; rows repeated at every stage are stacked as matrices
        # (one column per stage) so the graph, and its generated code, stay small.
        # The numbers are derived from p once and shared by every interval.
        shared = len(args) - 1
        mapped = interval.map("intervals", "serial", N, [shared], [])
        per_stage = [X[:, :-1], U] + ([ca.repmat(hk, 1, N)] if free_time else [])
        gaps = X[:, 1:] - mapped(*per_stage, parametric.derive_numbers(vehicle))
        rows: list[tuple[Any, Any, Any]] = [(gaps, 0.0, 0.0)]
        extras: dict[int, list[tuple[Any, Any, Any]]] = {0: [(X[:, 0] - start, 0.0, 0.0)], N: []}
        off = 18
        hull = vehicle[parametric.layout.index("geometry.hull_radius")] + opts.clearance
        for _ in range(opts.obstacles):
            centre, radius = P[off : off + 3], P[off + 3]
            d2 = ca.sum1((X[0:3, :] - ca.repmat(centre, 1, N + 1)) ** 2) - (radius + hull) ** 2
            rows.append((d2[:, :N], 0.0, ca.inf))
            extras[N].append((d2[:, N], 0.0, ca.inf))
            off += 4
        for k in opts.waypoint_stages:
            extras.setdefault(k, []).append((X[0:3, k] - P[off : off + 3], 0.0, 0.0))
            off += 3
        pos_tol, att_tol = opts.target_tolerance
        v_tol = opts.end_speed_tolerance
        extras[N] += [
            (X[0:3, N] - target[0:3], -pos_tol, pos_tol),
            (X[3:6, N] - target[3:6], -att_tol, att_tol),
            (X[6:12, N] - ca.DM(np.array(opts.end_velocity)), -v_tol, v_tol),
        ]
        tail: list[tuple[Any, Any, Any]] = []
        if opts.rate_max is not None:  # couples neighbouring stages: IPOPT only
            du = U[:, 1:] - U[:, :-1]
            tail.append((du - opts.rate_max * ca.repmat(hk, m, N - 1), -ca.inf, 0.0))
            tail.append((du + opts.rate_max * ca.repmat(hk, m, N - 1), 0.0, ca.inf))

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

        if opts.objective == "time":
            cost = T
        else:
            energy = ca.sumsqr(U) * hk
            cost = energy + (opts.time_weight * T if T is not None else 0)
        self._nlp = {"x": W, "f": cost, "g": ca.vertcat(*g), "p": P}
        self._lbg = _read_only(np.concatenate(lbg))
        self._ubg = _read_only(np.concatenate(ubg))
        self._g_fn = ca.Function("constraints", [W, P], [self._nlp["g"]])
        self.n_p = n_p
        self.n_request = n_request

        # variable bounds: the states' here, the thrusts' per vehicle (variable_bounds)
        lbx = np.full((N + 1, n), -np.inf)
        ubx = np.full((N + 1, n), np.inf)
        lbx[:, 4], ubx[:, 4] = -PITCH_LIMIT, PITCH_LIMIT
        if opts.depth_window is not None:
            lbx[:, 2], ubx[:, 2] = opts.depth_window
        self._state_bounds = (lbx, ubx)
        self._lbx, self._ubx = self.variable_bounds(problem.thrust_min, problem.thrust_max)

    def variable_bounds(
        self, thrust_min: np.ndarray, thrust_max: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The decision variables' bounds for the thrust bounds of a solve.

        Parameters
        ----------
        thrust_min, thrust_max : numpy.ndarray, shape (n_thrusters,)
            The thrust bounds a plan keeps (N): the planner's and the
            vehicle's, intersected (:attr:`PlanProblem.thrust_min
            <uv_casadi.ocp.problem.PlanProblem.thrust_min>` of the solve's
            vehicle).

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            ``lbx`` and ``ubx``, each of shape (n_w,), read-only: the thrust
            bounds at every interval, |theta| below the pitch limit, the depth
            window, and T's bounds (or its fixed value).
        """
        opts = self.problem.options
        N = opts.intervals
        lbx, ubx = self._state_bounds
        lbu = np.tile(np.asarray(thrust_min, dtype=float), (N, 1))
        ubu = np.tile(np.asarray(thrust_max, dtype=float), (N, 1))
        t_bounds = opts.t_bounds if opts.free_time else (opts.t_final, opts.t_final)
        return (
            _read_only(self.layout.pack(lbx, lbu, t_bounds[0])),
            _read_only(self.layout.pack(ubx, ubu, t_bounds[1])),
        )

    def parameters(self, request: PlanRequest, p: np.ndarray) -> np.ndarray:
        """The NLP's parameter vector: ``request.parameters``, then the vehicle's ``p``.

        Parameters
        ----------
        request : PlanRequest
        p : numpy.ndarray, shape (p size,)
            The vehicle's numbers (:meth:`uv_casadi.VehicleParams.to_vector`),
            checked (:meth:`uv_casadi.ocp.problem.PlanProblem.for_vehicle`).

        Returns
        -------
        numpy.ndarray, shape (n_p,)
        """
        return np.concatenate([request.parameters, p])

    @property
    def vehicle_slice(self) -> slice:
        """Where the vehicle's ``p`` sits in the NLP's parameter vector."""
        return slice(self.n_request, self.n_p)

    @property
    def nlp(self) -> dict[str, Any]:
        """The NLP as CasADi's ``nlpsol`` takes it: ``{"x": w, "f": cost, "g": g, "p": P}`` (MX)."""
        return dict(self._nlp)

    @property
    def lbx(self) -> np.ndarray:
        """Lower bounds of the decision variables for the planner's own vehicle, shape (n_w,),
        read-only (another vehicle's: :meth:`variable_bounds`)."""
        return self._lbx

    @property
    def ubx(self) -> np.ndarray:
        """Upper bounds of the decision variables for the planner's own vehicle, shape (n_w,),
        read-only (another vehicle's: :meth:`variable_bounds`)."""
        return self._ubx

    @property
    def lbg(self) -> np.ndarray:
        """Lower bounds of the constraints, shape (n_g,), read-only."""
        return self._lbg

    @property
    def ubg(self) -> np.ndarray:
        """Upper bounds of the constraints, shape (n_g,), read-only."""
        return self._ubg

    @property
    def n_w(self) -> int:
        """Number of decision variables."""
        return self.layout.n_w

    @property
    def n_g(self) -> int:
        """Number of constraints."""
        return int(self._lbg.size)

    @property
    def equality(self) -> np.ndarray:
        """Which constraints are equalities (lbg == ubg), shape (n_g,) of bool."""
        return self._lbg == self._ubg

    def constraints(self, w: np.ndarray, parameters: np.ndarray) -> np.ndarray:
        """The constraint values g(w, P), shape (n_g,), for the NLP parameters P (n_p,)."""
        return np.asarray(self._g_fn(w, parameters)).ravel()

    def max_violation(
        self,
        w: np.ndarray,
        g: np.ndarray,
        lbx: np.ndarray | None = None,
        ubx: np.ndarray | None = None,
    ) -> float:
        """Largest violation of a bound or constraint at ``w`` with constraint values ``g``.

        ``lbx`` and ``ubx`` are the solve's variable bounds (:meth:`variable_bounds`);
        by default the planner's own vehicle's.
        """
        lbx = self._lbx if lbx is None else lbx
        ubx = self._ubx if ubx is None else ubx
        return float(
            max(
                np.max(np.maximum(self._lbg - g, 0.0), initial=0.0),
                np.max(np.maximum(g - self._ubg, 0.0), initial=0.0),
                np.max(np.maximum(lbx - w, 0.0), initial=0.0),
                np.max(np.maximum(w - ubx, 0.0), initial=0.0),
            )
        )
