"""Nonlinear model predictive control on the controller's model: :class:`NonlinearMPC`.

The optimal control problem solved at each control time ``t`` from the
estimated state ``x_hat`` is the planner's multiple-shooting problem
(:mod:`uv_casadi.ocp.transcription`) with a tracking objective in place of
the hard target::

    min   sum_{k=1..N} |x_k - r_k|^2_Q  (x Q_N at k = N)
        + sum_{k=0..N-1} |u_k - u^ref_k|^2_R + |u_k - u_{k-1}|^2_S
    s.t.  x_0 = x_hat,   x_{k+1} = F(x_k, u_k; numbers)   (RK4, ``substeps`` per interval)
          thrust bounds (the planner's and the vehicle's), |u_k - u_{k-1}| <= rate_max h,
          z_min <= z_k <= z_max, spheres kept clear as in ``plan``

over a horizon of ``intervals`` intervals of ``h = horizon / intervals``.
``numbers`` are the controller's vehicle numbers (``model.numbers``) with
the current replaced by the estimator's estimate at every step: the
current is an input of the problem, never a rebuild.  ``u_{-1}`` is the
thrust applied last.

It is solved by Gauss-Newton SQP.  The objective is a sum of squares of
terms linear in the variables, so its Gauss-Newton Hessian is exact and
constant; each iteration linearises the shooting map at the current
iterate (one call of a compiled C function for all intervals: the next
states and the exact Jacobians ``A_k``, ``B_k``).  Without constraint rows
(no depth window, rate bound or obstacle) a Riccati recursion in C gives the
QP's unconstrained minimiser as a feedback ``du = k + K e_0`` of the state's
change (O(N) in the intervals); where it keeps the thrust bounds it is the
step.  Otherwise the states are condensed out (``dx = Phi e_0 + Gamma du +
c``; the recursions compiled too) and the dense QP in the thrusts is solved
with a CasADi QP solver (DAQP by default).

* ``method="rti"``: the real-time iteration (Diehl's RTI, as in acados):
  one SQP iteration per control step, split into a **preparation** phase
  before the state is known (:meth:`NonlinearMPC.prepare`: shift the
  previous solution, linearise, condense) and a **feedback** phase
  (:meth:`NonlinearMPC.feedback`: one QP with the new ``x_hat``).
* ``method="sqp"``: full re-solves, iterations until the step is below
  ``tolerance``, at most ``max_iterations``.

The first step of a run, from a guess rather than a previous solution, is
iterated to convergence (at most ``first_iterations``) whatever the method.
A step whose QP fails, that does not converge within its budget, or that
exceeds its ``deadline`` (s of wall-clock time) is *flagged* and the
shifted previous solution is applied: the loop never stops.  Every thrust
returned lies within the bounds.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.linalg import lapack

from ..caching import BoundedCache
from ..errors import InputError
from ..model.vector import STRUCTURAL_PARAMS
from ..model.vehicle import VehicleModel
from ..simulation.integrators import RK4
from ..validation import check_choice, check_instance, check_integer, check_number, check_vector
from .reference import Reference, _unwrap_scalar, unwrap_near

__all__ = ["ACROSS_SPREAD", "DEFAULT_WEIGHTS", "MpcOptions", "MpcStep", "NonlinearMPC"]

DEFAULT_WEIGHTS: dict[str, tuple[float, ...]] = {
    "position": (3000.0, 3000.0, 3000.0),
    "across": (27000.0,),
    "attitude": (1.0, 6000.0, 12000.0),
    "velocity": (5.0, 5.0, 5.0),
    "rate": (5.0, 5.0, 5.0),
    "thrust": (0.01,),
    "thrust_rate": (1.0,),
}
"""Default weights of the tracking objective: position (1/m^2), attitude
[roll, pitch, yaw] (1/rad^2; roll is not actuated and only lightly
weighted), velocity (s^2/m^2), angular rate (s^2/rad^2), thrust (1/N^2)
and thrust change per interval (1/N^2); ``across`` (1/m^2) is added to the position's
on its horizontal part across the reference's heading at each stage (the hull's sway: no
thruster pushes that way), a weight matrix ``position + across n n'`` with ``n = (-sin psi,
cos psi, 0)``, divided by how well the position is known (:data:`ACROSS_SPREAD`).  At
27000 (since 2026-12-25; the sway weighed as the rest before) a sideways drift the turn into
a weak current leaves is held within millimetres, where before it was left alone until a
surge oscillation of 60 mm/s became the 8 s problem's answer: with perfect sensors 93 of 100
Monte Carlo plants in currents succeed (91 before), every still-water one (99), the median
hold 0.015 m (0.028); the default sensors keep 1/800 of the weight and their 90 / 100
(``bench_mpc.py --skip-speed [--sensors default] [--current-speed 0]``, docs/mpc.md).  Yaw
weighs four times a metre of position per radian: holding station in a current, a yaw
error and a sideways drift trade against each other (the hull has no sway thrust); at 4000, before,
the last degree of yaw settled too slowly to hold 1 deg from 10 s after the plan
(``bench_mpc.py --oracle``, docs/mpc.md).  Pitch weighs 6000 (2000 before 2026-12-25): the
hull makes vertical force only by pitching, so a controller correcting depth and position
from noisy sensors pitched about 1 deg (standard deviation) at rest and its attitude
error reached 3-3.5 deg: 11 of 100 still-water runs missed the 3 deg with the default
sensors, none at 6000 (``bench_mpc.py --skip-speed --sensors default --current-speed 0``,
commits ad20fee and 0accd15; docs/mpc.md)."""

METHODS = ("rti", "sqp")
QP_SOLVERS = ("daqp", "qpoases")
STATUS_OK = "ok"
_POTRF, _POTRS = lapack.dpotrf, lapack.dpotrs
QP_REGULARISATION = 1e-12
"""Where the condensed Hessian is not positive definite in floating point and the QP
solver fails on it, the QP is solved again with this times its largest diagonal entry
added to the diagonal."""
GAP_RESEED = 1.0
"""A shooting gap (m, rad, m/s or rad/s over one interval) beyond which the iterate is
no trajectory of the model any more (the real-time iteration diverged, e.g. between
the linearised rows of an obstacle, or far from its solution with the thrusts
saturated): its states are then simulated afresh from its first node under its thrusts,
the step takes damped Gauss-Newton iterations with a line search on the simulated cost
(as the first step does, at most ``max_iterations``) rather than one full step, and it is
flagged ``"reseeded"`` (or ``"budget"`` where those iterations do not converge)."""
SQP_TOLERANCE = 0.01
"""Default ``tolerance`` (N) of ``method="sqp"``: a step has converged when no thrust of its
horizon changes by more than this (a 4000th of the paper's 40 N).  Gauss-Newton converges
only linearly where the tracking residuals are not zero: holding at rest it contracts by
about 0.75 an iteration, and with an estimator that learns the vehicle (closed_loop's
default) the numbers move at every step, so a step starts some 0.03 N from its solution.
At 1e-3 N (before 2026-12-25) ten iterations did not reach it on 120 of the 400 steps of
``bench_mpc.py``'s ``sqp`` row, each flagged ``"budget"``, for thrusts a few mN from the
converged ones."""
FIRST_STEP_TOLERANCE = 1e-3
"""The convergence of a run's first step and of a reseeded one (N, or ``tolerance`` if
smaller): from a guess, not a previous solution, they are iterated further, whatever the
method."""
HEADING_ACCEPT_SIGMAS = 3.0
"""The held heading turns to face the estimated current once the estimate lies this many
standard deviations from still water (the distance of its horizontal components, each in
its own standard deviation: ``hypot(c_n / sd_n, c_e / sd_e)``) and its horizontal speed
exceeds the reference's ``current_threshold``.  Until 2026-12-25 the speed was compared
with this many times ``hypot(sd_n, sd_e)``: 3 sqrt(2) = 4.2 standard deviations of each
component, so a current the filter had resolved (31 mm/s, 10 mm/s each) was held
sideways and pushed the hull 0.35 m off."""
HEADING_RELEASE_SIGMAS = 2.0
"""Having turned, the held heading turns back to the target's only once the estimate lies
within this many standard deviations of still water (as :data:`HEADING_ACCEPT_SIGMAS`),
or its speed below the threshold times ``HEADING_RELEASE_SIGMAS /
HEADING_ACCEPT_SIGMAS`` (two thirds of it)."""


def _sigmas_from_still(current: np.ndarray, std: np.ndarray) -> float:
    """How many standard deviations a horizontal current estimate lies from still water.

    ``hypot(c_n / sd_n, c_e / sd_e)`` (the Mahalanobis distance of the two
    components with their correlation left out); a component known exactly
    (``sd = 0``) counts as infinitely far unless it is 0 itself, one whose
    spread is not a number (NaN or infinite) as unknown (it adds nothing), and
    a negative spread as its magnitude.
    """
    z = 0.0
    for c, sd in zip(current.tolist(), std.tolist(), strict=True):
        sd = abs(sd)
        if not math.isfinite(sd):
            continue
        if sd > 0.0:
            z = math.hypot(z, c / sd)
        elif c != 0.0:
            return math.inf
    return z


ACROSS_SPREAD = 0.002
"""The position spread (m) that halves the ``across`` weight: stage ``k``'s is
``across / (1 + n_k' C n_k / ACROSS_SPREAD**2)``, ``C`` the horizontal position estimate's
covariance (:meth:`NonlinearMPC.set_position_covariance`, which
:func:`~uv_casadi.control.closed_loop` sets at every step) and ``n_k`` the horizontal
unit vector across the reference's heading.  The hull moves sideways only by turning
(and, in a current, by letting the water push it at an angle), so correcting an offset
costs heading: worth it for a navigation known to millimetres, not for one known to
centimetres, whose own spread is most of what it would correct.  At 2 mm the default
sensors' 5-6 cm spread (a USBL fix) leaves them about 1/800 of the weight and exact
sensors all of it."""

STAGE_WEIGHTS = 13
"""Numbers per stage of the objective's state weight matrix ``Q_k``: its 12 diagonal entries,
then its north-east entry (``Q_k[0, 1] = Q_k[1, 0]``, the horizontal position's coupling that
the ``across`` weight gives; :func:`_stage_matrix`)."""


def _stage_matrix(q: ca.SX) -> ca.SX:
    """The 12 x 12 weight matrix of a stage's :data:`STAGE_WEIGHTS` numbers (symbolic)."""
    Q = ca.SX(ca.diag(q[:12]))
    Q[0, 1] = q[12]
    Q[1, 0] = q[12]
    return Q


def _stage_matrices(q: np.ndarray) -> np.ndarray:
    """The weight matrices (n, 12, 12) of stages' :data:`STAGE_WEIGHTS` numbers (n, 13)."""
    Q = np.zeros((q.shape[0], 12, 12))
    idx = np.arange(12)
    Q[:, idx, idx] = q[:, :12]
    Q[:, 0, 1] = Q[:, 1, 0] = q[:, 12]
    return Q


def _weights(name: str, value: Any, n: int) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float)) if not isinstance(value, str) else None
    if arr is None or arr.ndim != 1 or arr.size not in (1, n):
        raise InputError(f"weights[{name!r}]", f"must be 1 or {n} numbers, got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"weights[{name!r}]", f"must be finite and >= 0, got {value!r}")
    return np.broadcast_to(arr, (n,)).astype(float)


@dataclass(frozen=True)
class MpcOptions:
    """The options of a :class:`NonlinearMPC`, validated.

    Attributes
    ----------
    horizon : float
        Prediction horizon (s); default 8.
    intervals : int
        Shooting intervals over the horizon; default 40.
    substeps : int
        RK4 steps per interval; default 2.
    method : {"rti", "sqp"}
        One SQP iteration per step (real-time iteration) or iterations to
        convergence.
    max_iterations : int
        SQP iterations allowed per step with ``"sqp"`` (the budget in
        iterations, the same on every machine).
    first_iterations : int
        SQP iterations allowed at the first step of a run.
    tolerance : float
        ``"sqp"`` stops when no thrust changes by more than this (N);
        default 0.01 (``SQP_TOLERANCE``).  The first step of a run and
        a reseeded one iterate to at most ``FIRST_STEP_TOLERANCE``.
    deadline : float or None
        Wall-clock budget of a step (s); ``None``: none (seeded runs are
        then the same on every machine).
    thrust_min, thrust_max : float or sequence of float
        The controller's bounds (N); the vehicle's saturation is applied
        on top.
    rate_max : float or None
        Bound on the thrust's rate of change (N/s).
    depth_window : (float, float) or None
        (z_min, z_max) (m, down positive).
    obstacles : sequence of (x, y, z, radius)
        Spheres (m) kept clear by the hull radius plus ``clearance``.
    clearance : float
        Margin (m) from each obstacle.
    weights : dict
        Overrides of :data:`DEFAULT_WEIGHTS` by key.
    terminal_factor : float
        The last stage's state weight is ``terminal_factor`` times Q.
    qp_solver : {"daqp", "qpoases"}
        The dense QP solver used when a bound binds (daqp, the default, prints nothing).
        qpOASES prints its licence banner on stdout on first use.
    compiled : bool or None
        Compile the linearisation to C (``None``: unless ``UV_CASADI_NO_COMPILE``).
    current_filter : float
        Time constant (s) of the first-order filter through which the
        estimated current reaches the model (0: none); default 5.
    """

    horizon: float = 8.0
    intervals: int = 40
    substeps: int = 2
    method: str = "rti"
    max_iterations: int = 10
    first_iterations: int = 30
    tolerance: float = SQP_TOLERANCE
    deadline: float | None = None
    thrust_min: Any = -40.0
    thrust_max: Any = 40.0
    rate_max: float | None = None
    depth_window: tuple[float, float] | None = None
    obstacles: Any = ()
    clearance: float = 0.2
    weights: Any = field(default_factory=dict)
    terminal_factor: float = 10.0
    qp_solver: str = "daqp"
    compiled: bool | None = None
    current_filter: float = 5.0

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("horizon", check_number("horizon", self.horizon, unit="s", positive=True))
        put("intervals", check_integer("intervals", self.intervals, minimum=2, maximum=400))
        put("substeps", check_integer("substeps", self.substeps, minimum=1, maximum=20))
        put("method", check_choice("method", self.method, METHODS))
        put("max_iterations", check_integer("max_iterations", self.max_iterations, minimum=1))
        put("first_iterations", check_integer("first_iterations", self.first_iterations,
                                              minimum=1))  # fmt: skip
        put("tolerance", check_number("tolerance", self.tolerance, unit="N", positive=True))
        if self.deadline is not None:
            put("deadline", check_number("deadline", self.deadline, unit="s", positive=True))
        for name in ("thrust_min", "thrust_max"):
            value = getattr(self, name)
            if np.ndim(value) == 0:
                put(name, check_number(name, value, unit="N"))
            else:
                put(name, tuple(float(v) for v in check_vector(name, value, len(value), unit="N")))
        if self.rate_max is not None:
            put("rate_max", check_number("rate_max", self.rate_max, unit="N/s", positive=True))
        if self.depth_window is not None:
            zl, zh = check_vector("depth_window", self.depth_window, 2, unit="m",
                                  what="(z_min, z_max)")  # fmt: skip
            if not zl < zh:
                raise InputError(
                    "depth_window", f"must have z_min < z_max, got {self.depth_window}"
                )
            put("depth_window", (float(zl), float(zh)))
        obstacles = [] if self.obstacles is None else list(self.obstacles)
        obs = []
        for i, o in enumerate(obstacles):
            v = check_vector(f"obstacles[{i}]", o, 4, unit="m", what="(x, y, z, radius)")
            if v[3] <= 0:
                raise InputError(f"obstacles[{i}]", f"must have a positive radius, got {v[3]:g}")
            obs.append(tuple(float(x) for x in v))
        put("obstacles", tuple(obs))
        put("clearance", check_number("clearance", self.clearance, unit="m", non_negative=True))
        check_instance("weights", self.weights, dict, "of weight names to numbers")
        unknown = set(self.weights) - set(DEFAULT_WEIGHTS)
        if unknown:
            raise InputError(
                "weights",
                f"has unknown keys {sorted(unknown)}; expected some of {sorted(DEFAULT_WEIGHTS)}",
            )
        put("terminal_factor", check_number("terminal_factor", self.terminal_factor,
                                            non_negative=True))  # fmt: skip
        put("qp_solver", check_choice("qp_solver", self.qp_solver, QP_SOLVERS))
        put("current_filter", check_number("current_filter", self.current_filter, unit="s",
                                           non_negative=True))  # fmt: skip

    @property
    def interval(self) -> float:
        """Length of one interval, h (s)."""
        return self.horizon / self.intervals

    def weight(self, name: str, n: int) -> np.ndarray:
        """The weights of one group (n values)."""
        return _weights(name, self.weights.get(name, DEFAULT_WEIGHTS[name]), n)

    def describe(self) -> dict[str, Any]:
        """JSON-ready options."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            out[name] = [list(v) for v in value] if name == "obstacles" else value
        out["weights"] = {k: self.weight(k, len(v) if k not in ("thrust", "thrust_rate") else 1)
                          .tolist() for k, v in DEFAULT_WEIGHTS.items()}  # fmt: skip
        return out


@dataclass
class MpcStep:
    """One control step.

    Attributes
    ----------
    thrust : numpy.ndarray, shape (n_thrusters,)
        The thrust to apply now (N), within the bounds.
    status : str
        ``"ok"``, or why the step was flagged: ``"qp_failed"``,
        ``"budget"`` (not converged within ``max_iterations``),
        ``"deadline"`` or ``"reseeded"`` (the previous iterate had diverged
        from the model, :data:`GAP_RESEED`, and was simulated afresh, the step
        damped).
    iterations : int
        SQP iterations taken.
    solve_time, prepare_time, feedback_time : float
        Wall time (s): in all, and of the two phases (the feedback phase is
        the latency between the state's arrival and the thrust).
    states : numpy.ndarray, shape (N + 1, 12)
        The predicted states over the horizon.
    thrusts : numpy.ndarray, shape (N, n_thrusters)
        The predicted thrusts.
    """

    thrust: np.ndarray
    status: str
    iterations: int
    solve_time: float
    prepare_time: float
    feedback_time: float
    states: np.ndarray
    thrusts: np.ndarray

    @property
    def flagged(self) -> bool:
        """The step did not end with a solved QP in its budget."""
        return self.status != STATUS_OK


def _substep_function(model: VehicleModel) -> ca.Function:
    """``mpc_substep(state, thrust, dt, numbers) -> (next_state, A, B)``: one RK4 step.

    With its exact Jacobians ``A = d next_state / d state`` (12, 12) and
    ``B = d next_state / d thrust`` (12, m), carried through the stages:
    with ``J_i = d f / d (x, u)`` at stage ``i`` (the right-hand side's
    Jacobian, 77 of its 144 state entries structurally non-zero), stage
    ``i``'s sensitivity is ``J_i`` times its point's, as the RK4 sums make
    it.  About 13 400 operations, where differentiating the step's
    expression as a whole takes 27 700 (reverse mode) or 32 000 (forward).
    The step is the one of :func:`uv_casadi.simulation.integrators.numbers_step`
    (the same stages and sums, in the same order).
    """
    par = model.parametric
    rhs = par.dynamics_numbers
    n_num, m = rhs.size1_in(2), model.n_thrusters
    xs, us, ps = ca.SX.sym("state", 12), ca.SX.sym("thrust", m), ca.SX.sym("numbers", n_num)
    flow = ca.Function("mpc_rhs", [xs, us, ps], [rhs(xs, us, ps)],
                       ["state", "thrust", "numbers"], ["state_dot"],
                       {"ad_weight": 1.0, "ad_weight_sp": 1.0})  # fmt: skip
    jac = flow.jacobian()  # (state, thrust, numbers, out_state_dot) -> d/d state, d/d thrust, ..
    x, u = ca.SX.sym("state", 12), ca.SX.sym("thrust", m)
    dt, numbers = ca.SX.sym("dt"), ca.SX.sym("numbers", n_num)
    eye = ca.SX.eye(12)
    stages: list[tuple[ca.SX, ca.SX, ca.SX]] = []  # k_i, d k_i / d x, d k_i / d u
    for row in RK4.a:
        xi, sx, su = x, eye, ca.SX.zeros(12, m)
        for aij, (kj, ax, au) in zip(row, stages, strict=True):
            if aij != 0.0:
                xi = xi + dt * aij * kj
                sx = sx + dt * aij * ax
                su = su + dt * aij * au
        k = flow(xi, u, numbers)
        jx, ju = jac(xi, u, numbers, k)[:2]
        stages.append((k, ca.mtimes(jx, sx), ca.mtimes(jx, su) + ju))
    incr, ix, iu = ca.SX.zeros(12), ca.SX.zeros(12, 12), ca.SX.zeros(12, m)
    for bi, (k, ax, au) in zip(RK4.b, stages, strict=True):
        if bi != 0.0:
            incr, ix, iu = incr + bi * k, ix + bi * ax, iu + bi * au
    pre = x + dt * incr
    xn = par.project_state(pre)
    jp = ca.jacobian(par.project_state(xs), xs)  # the identity for Euler angles
    jp = ca.substitute(jp, xs, pre)
    a = ca.mtimes(jp, eye + dt * ix)
    b = ca.mtimes(jp, dt * iu)
    xn, a, b = ca.cse([xn, ca.densify(a), ca.densify(b)])
    return ca.Function("mpc_substep", [x, u, dt, numbers], [xn, a, b],
                       ["state", "thrust", "dt", "numbers"], ["next_state", "A", "B"])  # fmt: skip


def _interval_function(
    model: VehicleModel, substeps: int, sub: ca.Function | None = None
) -> ca.Function:
    """``mpc_interval_<s>(state, thrust, h, numbers) -> (next_state, A, B)``: ``s`` RK4 steps.

    The sub-step's Function (``sub``, default :func:`_substep_function` of
    ``model``) is called ``s`` times and its Jacobians chained, ``A = A_s ...
    A_1``, ``B = A_s (... B_1) + B_s``: the C code holds one sub-step, whatever ``s``.
    """
    if sub is None:
        sub = _substep_function(model)
    m, n_num = model.n_thrusters, sub.size1_in(3)
    x, u = ca.MX.sym("state", 12), ca.MX.sym("thrust", m)
    h, numbers = ca.MX.sym("h"), ca.MX.sym("numbers", n_num)
    dt = h / substeps
    xn, a, b = sub(x, u, dt, numbers)
    for _ in range(substeps - 1):
        xn, ak, bk = sub(xn, u, dt, numbers)
        a, b = ca.mtimes(ak, a), ca.mtimes(ak, b) + bk
    return ca.Function(
        f"mpc_interval_{substeps}", [x, u, h, numbers], [xn, a, b],
        ["state", "thrust", "h", "numbers"], ["next_state", "A", "B"],
    )  # fmt: skip


def _states_function(sub: ca.Function, substeps: int) -> ca.Function:
    """``mpc_states_<s>(state, thrust, h, numbers) -> next_state``: an interval without Jacobians.

    The next state of the sub-step ``sub`` (:func:`_substep_function`, the one
    :func:`_interval_function` chains) alone, from its own expressions, so the
    same numbers bit for bit, for rollouts that need no sensitivities
    (:meth:`NonlinearMPC._simulate`).
    """
    ins = sub.sx_in()
    only = ca.Function("mpc_substep_state", ins, [sub.call(ins)[0]], sub.name_in(),
                       ["next_state"])  # fmt: skip
    m, n_num = sub.size1_in(1), sub.size1_in(3)
    x, u = ca.MX.sym("state", 12), ca.MX.sym("thrust", m)
    h, numbers = ca.MX.sym("h"), ca.MX.sym("numbers", n_num)
    xn = x
    for _ in range(substeps):
        xn = only(xn, u, h / substeps, numbers)
    return ca.Function(f"mpc_states_{substeps}", [x, u, h, numbers], [xn],
                       ["state", "thrust", "h", "numbers"], ["next_state"])  # fmt: skip


def _sweep_functions(m: int) -> list[ca.Function]:
    """The stages of the condensing's two recursions, for ``m`` thrusters.

    * ``mpc_forward_stage(A, phi_c, d) -> phi_c_next``: ``A [Phi | c] + [0 | d]`` (12 x 13);
    * ``mpc_forward_block(A, gamma) -> gamma_next``: ``A Gamma_kj`` (12 x m);
    * ``mpc_backward(P, w, A, q, y) -> (P_prev, w_prev)``:
      ``A' P A + Q`` and ``Q y + A' w``, ``Q`` the stage's weight matrix of its
      :data:`STAGE_WEIGHTS` numbers ``q`` (:func:`_stage_matrix`);
    * ``mpc_condensed_rows(B, P, w, Phi) -> (BtP, g, Gx)``: ``B' P``, ``B' w``
      and ``B' P Phi`` (a row block of the gradient and of its coupling to e0);
    * ``mpc_hessian_block(BtP, gamma) -> H_block``: ``B_i' P_{i+1} Gamma_{i+1,j}``.
    """
    a = ca.SX.sym("A", 12, 12)
    phic, d = ca.SX.sym("phi_c", 12, 13), ca.SX.sym("d", 12)
    nxt = ca.mtimes(a, phic) + ca.horzcat(ca.SX.zeros(12, 12), d)
    stage = ca.Function("mpc_forward_stage", [a, phic, d], [nxt], ["A", "phi_c", "d"],
                        ["phi_c_next"])  # fmt: skip
    g = ca.SX.sym("gamma", 12, m)
    block = ca.Function("mpc_forward_block", [a, g], [ca.mtimes(a, g)], ["A", "gamma"],
                        ["gamma_next"])  # fmt: skip
    p, w = ca.SX.sym("P", 12, 12), ca.SX.sym("w", 12)
    q, y = ca.SX.sym("q", STAGE_WEIGHTS), ca.SX.sym("y", 12)
    qm = _stage_matrix(q)
    p_prev = ca.mtimes(a.T, ca.mtimes(p, a)) + qm
    w_prev = ca.mtimes(qm, y) + ca.mtimes(a.T, w)
    back = ca.Function("mpc_backward", [p, w, a, q, y], [p_prev, w_prev],
                       ["P", "w", "A", "q", "y"], ["P_prev", "w_prev"])  # fmt: skip
    bm = ca.SX.sym("B", 12, m)
    phi = ca.SX.sym("Phi", 12, 12)
    btp = ca.mtimes(bm.T, p)
    rows = ca.Function("mpc_condensed_rows", [bm, p, w, phi],
                       [btp, ca.mtimes(bm.T, w), ca.mtimes(btp, phi)],
                       ["B", "P", "w", "Phi"], ["BtP", "g", "Gx"])  # fmt: skip
    btp_in = ca.SX.sym("BtP", m, 12)
    hblock = ca.Function("mpc_hessian_block", [btp_in, g], [ca.mtimes(btp_in, g)],
                         ["BtP", "gamma"], ["H_block"])  # fmt: skip
    return [stage, block, back, rows, hblock]


def _riccati_functions(m: int) -> list[ca.Function]:
    """The stages of the Riccati recursion of the unconstrained QP, for ``m`` thrusters.

    The QP's variables are the thrust changes ``du_k``; its state the
    12-vector ``dx_k`` with ``dx_0 = e0`` and ``dx_{k+1} = A_k dx_k + B_k du_k + d_k``,
    extended by the previous change ``du_{k-1}`` (``du_{-1} = 0``) for the
    thrust-rate term: ``xi_k = [dx_k; du_{k-1}]`` (16 with 4 thrusters).  Its
    cost is the condensed problem's, ``1/2 |dx_k + y_k|^2_Q`` per stage (``Q`` of
    :func:`_stage_matrix`) and
    ``1/2 r |du_k + a_k|^2 + 1/2 s |du_k - du_{k-1} + b_k|^2`` per interval
    (``y_k = x_k - r_k``, ``a_k = u_k - u^ref_k``, ``b_k = u_k - u_{k-1}``).

    * ``mpc_riccati_stage(P, p, A, B, d, a, b, q, y, rs) -> (P_prev, p_prev, K, k)``:
      the cost-to-go ``1/2 xi' P xi + p' xi`` of stage ``k + 1`` to stage ``k``'s,
      with the minimiser ``du_k = K xi_k + k`` (a 4 x 4 Cholesky factorisation of
      ``(r + s) I + G' P G``, ``G = [B; I]``), then stage ``k``'s own state cost
      (weights ``q``, :data:`STAGE_WEIGHTS` numbers, residual ``y``) added; ``rs = [r, s]``;
    * ``mpc_riccati_forward(Xi, K, k, A, B, d) -> (Xi_next, DU)``: ``xi_k = Xi_k [e0; 1]``
      carried forward under ``du_k = DU_k [e0; 1]``, ``DU_k = K Xi_k + [0 | k]``.
    """
    n = 12 + m
    P, p = ca.SX.sym("P", n, n), ca.SX.sym("p", n)
    A, B, d = ca.SX.sym("A", 12, 12), ca.SX.sym("B", 12, m), ca.SX.sym("d", 12)
    a, b = ca.SX.sym("a", m), ca.SX.sym("b", m)
    q, y, rs = ca.SX.sym("q", STAGE_WEIGHTS), ca.SX.sym("y", 12), ca.SX.sym("rs", 2)
    r, s = rs[0], rs[1]
    F = ca.diagcat(A, ca.SX(m, m))  # xi_{k+1} = F xi_k + G du_k + f
    G = ca.vertcat(B, ca.SX.eye(m))
    f = ca.vertcat(d, ca.SX(m, 1))
    E = ca.vertcat(ca.SX(12, m), ca.SX.eye(m))  # du_{k-1} = E' xi_k
    PG, pf = ca.mtimes(P, G), ca.mtimes(P, f) + p
    huu = (r + s) * ca.SX.eye(m) + ca.mtimes(G.T, PG)
    hux = ca.mtimes(PG.T, F) - s * E.T
    hu = r * a + s * b + ca.mtimes(G.T, pf)
    hxx = ca.mtimes(F.T, ca.mtimes(P, F)) + s * ca.mtimes(E, E.T)
    hx = ca.mtimes(F.T, pf) - s * ca.mtimes(E, b)
    # huu = L L' (Cholesky); M = L^-1 [hux | hu]
    L = [[ca.SX(0) for _ in range(m)] for _ in range(m)]
    for j in range(m):
        diag = huu[j, j] - sum((L[j][c] * L[j][c] for c in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(diag)
        for i in range(j + 1, m):
            off = huu[i, j] - sum((L[i][c] * L[j][c] for c in range(j)), ca.SX(0))
            L[i][j] = off / L[j][j]
    rhs = ca.horzcat(hux, hu)
    rows: list[ca.SX] = []
    for i in range(m):
        acc = rhs[i, :]
        for c in range(i):
            acc = acc - L[i][c] * rows[c]
        rows.append(acc / L[i][i])
    M = ca.vertcat(*rows)  # (m, n + 1)
    sol: list[ca.SX] = [ca.SX(0)] * m  # L' X = M, back substitution
    for i in reversed(range(m)):
        acc = M[i, :]
        for c in range(i + 1, m):
            acc = acc - L[c][i] * sol[c]
        sol[i] = acc / L[i][i]
    X = -ca.vertcat(*sol)
    K, kff = X[:, :n], X[:, n]
    Mx, mu = M[:, :n], M[:, n]
    P_prev = hxx - ca.mtimes(Mx.T, Mx)
    qm = _stage_matrix(q)
    P_prev = 0.5 * (P_prev + P_prev.T) + ca.diagcat(qm, ca.SX(m, m))
    p_prev = hx - ca.mtimes(Mx.T, mu) + ca.vertcat(ca.mtimes(qm, y), ca.SX(m, 1))
    stage = ca.Function(
        "mpc_riccati_stage", [P, p, A, B, d, a, b, q, y, rs],
        [ca.densify(P_prev), ca.densify(p_prev), ca.densify(K), ca.densify(kff)],
        ["P", "p", "A", "B", "d", "a", "b", "q", "y", "rs"], ["P_prev", "p_prev", "K", "k"],
    )  # fmt: skip
    Xi = ca.SX.sym("Xi", n, 13)
    Kk, kk = ca.SX.sym("K", m, n), ca.SX.sym("k", m)
    DU = ca.mtimes(Kk, Xi) + ca.horzcat(ca.SX(m, 12), kk)
    Xi_next = ca.mtimes(F, Xi) + ca.mtimes(G, DU) + ca.horzcat(ca.SX(n, 12), f)
    fwd = ca.Function(
        "mpc_riccati_forward", [Xi, Kk, kk, A, B, d], [ca.densify(Xi_next), ca.densify(DU)],
        ["Xi", "K", "k", "A", "B", "d"], ["Xi_next", "DU"],
    )  # fmt: skip
    return [stage, fwd]


_DRIVERS = r"""
/* uv_casadi: loops over the functions above, their pointers shifted interval by interval;
   arg, res, iw, w are work arrays as large as the largest function's (*_work). */
int uv_mpc_intervals(casadi_int n, casadi_int m, const casadi_real* x, const casadi_real* u,
                     const casadi_real* h, const casadi_real* numbers, casadi_real* next,
                     casadi_real* a, casadi_real* b, const casadi_real** arg, casadi_real** res,
                     casadi_int* iw, casadi_real* w) {
  casadi_int k;
  for (k = 0; k < n; ++k) {
    arg[0] = x + 12 * k; arg[1] = u + m * k; arg[2] = h; arg[3] = numbers;
    res[0] = next + 12 * k; res[1] = a + 144 * k; res[2] = b + 12 * m * k;
    if (UV_INTERVAL(arg, res, iw, w, 0)) return 1;
  }
  return 0;
}

/* [Phi | c]_{k+1} = A_k [Phi | c]_k + [0 | d_k] (phic: n + 1 column-major 12 x 13 blocks,
   the first set), Gamma_{k+1,j} = A_k Gamma_{k,j} for j < k and B_k for j = k (g: n + 1
   stages of n column-major 12 x m blocks, zero on entry) */
int uv_mpc_forward(casadi_int n, casadi_int m, const casadi_real* a, const casadi_real* b,
                   const casadi_real* d, casadi_real* phic, casadi_real* g,
                   const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int k, j, i;
  casadi_int blk = 12 * m, stage = n * blk;
  for (k = 0; k < n; ++k) {
    arg[0] = a + 144 * k; arg[1] = phic + 156 * k; arg[2] = d + 12 * k;
    res[0] = phic + 156 * (k + 1);
    if (mpc_forward_stage(arg, res, iw, w, 0)) return 1;
    for (j = 0; j < k; ++j) {
      arg[0] = a + 144 * k; arg[1] = g + stage * k + blk * j;
      res[0] = g + stage * (k + 1) + blk * j;
      if (mpc_forward_block(arg, res, iw, w, 0)) return 1;
    }
    for (i = 0; i < blk; ++i) g[stage * (k + 1) + blk * k + i] = b[blk * k + i];
  }
  return 0;
}

/* P_{k-1} = A_k' P_k A_k + Q_{k-1}, w_{k-1} = Q_{k-1} y_{k-1} + A_k' w_k, k = n-1..1,
   from P_{n-1} and w_{n-1} as given (p: n column-major 12 x 12 blocks; q: n rows of 13,
   Q's diagonal then its north-east entry) */
int uv_mpc_backward(casadi_int n, const casadi_real* a, const casadi_real* q,
                    const casadi_real* y, casadi_real* p, casadi_real* wv,
                    const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int k;
  for (k = n - 1; k > 0; --k) {
    arg[0] = p + 144 * k; arg[1] = wv + 12 * k; arg[2] = a + 144 * k;
    arg[3] = q + 13 * (k - 1); arg[4] = y + 12 * (k - 1);
    res[0] = p + 144 * (k - 1); res[1] = wv + 12 * (k - 1);
    if (mpc_backward(arg, res, iw, w, 0)) return 1;
  }
  return 0;
}

/* The condensed Hessian h (n m x n m, both triangles; the diagonal blocks symmetrised)
   and rhs (n m x 13, column-major): B_i' w_{i+1} in column 0, B_i' P_{i+1} Phi_{i+1} in
   columns 1-12; p and wv as uv_mpc_backward's, phic and g as uv_mpc_forward's; tmp holds
   m (25 + m) numbers */
int uv_mpc_condensed(casadi_int n, casadi_int m, const casadi_real* b, const casadi_real* p,
                     const casadi_real* wv, const casadi_real* phic, const casadi_real* g,
                     casadi_real* h, casadi_real* rhs, casadi_real* tmp,
                     const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int i, j, r, c;
  casadi_int nu = n * m, blk = 12 * m, stage = n * blk;
  casadi_real *btp = tmp, *gi = tmp + blk, *gx = gi + m, *hij = gx + blk;
  for (i = 0; i < n; ++i) {
    arg[0] = b + blk * i; arg[1] = p + 144 * i; arg[2] = wv + 12 * i;
    arg[3] = phic + 156 * (i + 1);
    res[0] = btp; res[1] = gi; res[2] = gx;
    if (mpc_condensed_rows(arg, res, iw, w, 0)) return 1;
    for (r = 0; r < m; ++r) {
      rhs[i * m + r] = gi[r];
      for (c = 0; c < 12; ++c) rhs[(c + 1) * nu + i * m + r] = gx[c * m + r];
    }
    for (j = 0; j <= i; ++j) {
      arg[0] = btp; arg[1] = g + stage * (i + 1) + blk * j;
      res[0] = hij;
      if (mpc_hessian_block(arg, res, iw, w, 0)) return 1;
      for (r = 0; r < m; ++r) {
        for (c = 0; c < m; ++c) {
          if (j < i) {
            h[(i * m + r) * nu + j * m + c] = hij[c * m + r];
            h[(j * m + c) * nu + i * m + r] = hij[c * m + r];
          } else {
            h[(i * m + r) * nu + i * m + c] = 0.5 * (hij[c * m + r] + hij[r * m + c]);
          }
        }
      }
    }
  }
  return 0;
}

/* States x_{k+1} = F(x_k, u_k) from x_0 (x: n + 1 rows of 12, the first given), without
   Jacobians (UV_STATES is the states Function's name) */
int uv_mpc_simulate(casadi_int n, casadi_int m, casadi_real* x, const casadi_real* u,
                    const casadi_real* h, const casadi_real* numbers, const casadi_real** arg,
                    casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int k;
  for (k = 0; k < n; ++k) {
    arg[0] = x + 12 * k; arg[1] = u + m * k; arg[2] = h; arg[3] = numbers;
    res[0] = x + 12 * (k + 1);
    if (UV_STATES(arg, res, iw, w, 0)) return 1;
  }
  return 0;
}

/* The Riccati recursion of the unconstrained QP (mpc_riccati_stage, k = n-1..0) from the
   last stage's cost, Q_n and Q_n y_n: the gains kg (n column-major m x (12 + m)
   blocks) and kf (n m-vectors) of du_k = K_k [dx_k; du_{k-1}] + k_k.  q: n + 1 rows of 13
   (stage k's weight matrix: its diagonal, then its north-east entry), y: n + 1 rows of 12
   (stage k's residual; row 0 of both unused); ua, ub: n rows of m; rs = [r, s];
   pp holds 2 ((12 + m)^2 + 12 + m) numbers. */
int uv_mpc_riccati(casadi_int n, casadi_int m, const casadi_real* a, const casadi_real* b,
                   const casadi_real* d, const casadi_real* ua, const casadi_real* ub,
                   const casadi_real* q, const casadi_real* y, const casadi_real* rs,
                   casadi_real* pp, casadi_real* kg, casadi_real* kf,
                   const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int k, r, nn = 12 + m, blk = nn * nn;
  casadi_real *pc = pp, *vc = pp + blk, *pn = vc + nn, *vn = pn + blk, *t;
  for (r = 0; r < blk; ++r) pc[r] = 0.0;
  for (r = 0; r < nn; ++r) vc[r] = 0.0;
  for (r = 0; r < 12; ++r) {
    pc[r * nn + r] = q[13 * n + r];
    vc[r] = q[13 * n + r] * y[12 * n + r];
  }
  pc[1] = pc[nn] = q[13 * n + 12];
  vc[0] += q[13 * n + 12] * y[12 * n + 1];
  vc[1] += q[13 * n + 12] * y[12 * n];
  for (k = n - 1; k >= 0; --k) {
    arg[0] = pc; arg[1] = vc; arg[2] = a + 144 * k; arg[3] = b + 12 * m * k;
    arg[4] = d + 12 * k; arg[5] = ua + m * k; arg[6] = ub + m * k; arg[7] = q + 13 * k;
    arg[8] = y + 12 * k; arg[9] = rs;
    res[0] = pn; res[1] = vn; res[2] = kg + m * nn * k; res[3] = kf + m * k;
    if (mpc_riccati_stage(arg, res, iw, w, 0)) return 1;
    t = pc; pc = pn; pn = t;
    t = vc; vc = vn; vn = t;
  }
  return 0;
}

/* The preparation in one call: uv_mpc_intervals at the first n of x's n + 1 rows, the gaps
   d_k = next_k - x_{k+1}, then uv_mpc_riccati */
int uv_mpc_prepare(casadi_int n, casadi_int m, const casadi_real* x, const casadi_real* u,
                   const casadi_real* h, const casadi_real* numbers, const casadi_real* ua,
                   const casadi_real* ub, const casadi_real* q, const casadi_real* y,
                   const casadi_real* rs, casadi_real* next, casadi_real* a, casadi_real* b,
                   casadi_real* d, casadi_real* pp, casadi_real* kg, casadi_real* kf,
                   const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  casadi_int i;
  if (uv_mpc_intervals(n, m, x, u, h, numbers, next, a, b, arg, res, iw, w)) return 1;
  for (i = 0; i < 12 * n; ++i) d[i] = next[i] - x[12 + i];
  return uv_mpc_riccati(n, m, a, b, d, ua, ub, q, y, rs, pp, kg, kf, arg, res, iw, w);
}

/* The unconstrained QP's solution for the state change e0 at stage 0: du_k (n rows of m)
   and dx_k (n + 1 rows of 12, dx_0 = e0), dx_{k+1} = A_k dx_k + B_k du_k + d_k; kg, kf as
   uv_mpc_riccati's, a, b, d as uv_mpc_intervals' and the gaps. */
int uv_mpc_rollout(casadi_int n, casadi_int m, const casadi_real* e0, const casadi_real* kg,
                   const casadi_real* kf, const casadi_real* a, const casadi_real* b,
                   const casadi_real* d, casadi_real* dx, casadi_real* du) {
  casadi_int k, r, c, nn = 12 + m;
  const casadi_real *kk, *ak, *bk;
  casadi_real acc;
  for (r = 0; r < 12; ++r) dx[r] = e0[r];
  for (k = 0; k < n; ++k) {
    kk = kg + m * nn * k;
    for (r = 0; r < m; ++r) {
      acc = kf[m * k + r];
      for (c = 0; c < 12; ++c) acc += kk[c * m + r] * dx[12 * k + c];
      if (k > 0) for (c = 0; c < m; ++c) acc += kk[(12 + c) * m + r] * du[m * (k - 1) + c];
      du[m * k + r] = acc;
    }
    ak = a + 144 * k; bk = b + 12 * m * k;
    for (r = 0; r < 12; ++r) {
      acc = d[12 * k + r];
      for (c = 0; c < 12; ++c) acc += ak[c * 12 + r] * dx[12 * k + c];
      for (c = 0; c < m; ++c) acc += bk[c * 12 + r] * du[m * k + c];
      dx[12 * (k + 1) + r] = acc;
    }
  }
  return 0;
}
"""
"""C loops over the interval and sweep Functions (``UV_INTERVAL`` is the interval Function's
name): one ctypes call per recursion instead of one per interval."""


class IntervalKernel:
    """The shooting map of every interval and its Jacobians, and the QP's recursions.

    The interval Function, its Jacobian-free twin (:func:`_states_function`),
    the stages of the condensing's two recursions (:func:`_sweep_functions`)
    and of the Riccati recursion (:func:`_riccati_functions`) are compiled to
    C once per model structure and number of RK4 sub-steps (cached on disk,
    :func:`uv_casadi.closedloop.kernel.load_library`) with a C loop over the
    intervals for each, called once through ctypes; where no compiler works
    (or ``compiled=False``), the interpreted interval Function is mapped over
    the intervals and the condensing's recursions run in numpy (there is no
    interpreted Riccati path: the controller condenses instead).

    Parameters
    ----------
    function : casadi.Function
        ``mpc_interval`` of :func:`_interval_function`.
    compiled : bool or None
        As :class:`~uv_casadi.closedloop.kernel.FunctionKernel`.
    states : casadi.Function
        Its Jacobian-free twin (:func:`_states_function` of the same sub-step).
    """

    def __init__(self, function: ca.Function, compiled: bool | None, states: ca.Function) -> None:
        import warnings

        from ..closedloop.kernel import compile_disabled, load_library
        from ..errors import CompilationError, CompilerWarning

        self.function = function
        self.states = states
        self.m = function.size1_in(1)
        self.n_num = function.size1_in(3)
        self._lib: Any = None
        self._maps: dict[int, ca.Function] = {}
        self._local = threading.local()
        want = (not compile_disabled()) if compiled is None else bool(compiled)
        if want:
            funcs = [function, self.states, *_sweep_functions(self.m),
                     *_riccati_functions(self.m)]  # fmt: skip
            name = function.name()
            defines = f"#define UV_INTERVAL {name}\n#define UV_STATES {self.states.name()}\n"
            try:
                self._lib, sizes = load_library(funcs, f"uv_{name}", defines + _DRIVERS)
            except CompilationError as exc:
                warnings.warn(
                    f"no C compiler could build {name} ({exc}); "
                    "using the interpreted CasADi function", CompilerWarning, stacklevel=3,
                )  # fmt: skip
        if self._lib is not None:
            n_arg, n_res, n_iw, n_w = (max(s[i] for s in sizes.values()) for i in range(4))
            self._sizes = (max(n_arg, 5), max(n_res, 3), max(n_iw, 1), max(n_w, 1))
            lib = self._lib
            i, p = ctypes.c_longlong, ctypes.c_void_p  # pointers passed as addresses
            for fn, args in ((lib.uv_mpc_intervals, [i, i] + [p] * 7),
                             (lib.uv_mpc_forward, [i, i] + [p] * 5),
                             (lib.uv_mpc_backward, [i] + [p] * 5),
                             (lib.uv_mpc_condensed, [i, i] + [p] * 8),
                             (lib.uv_mpc_riccati, [i, i] + [p] * 11),
                             (lib.uv_mpc_simulate, [i, i] + [p] * 4)):  # fmt: skip
                fn.restype = ctypes.c_int
                fn.argtypes = [*args, p, p, p, p]
            lib.uv_mpc_rollout.restype = ctypes.c_int
            lib.uv_mpc_rollout.argtypes = [i, i] + [p] * 8
            lib.uv_mpc_prepare.restype = ctypes.c_int
            lib.uv_mpc_prepare.argtypes = [i, i] + [p] * 20

    @property
    def is_compiled(self) -> bool:
        """Whether the compiled C code is in use."""
        return self._lib is not None

    def _scratch(self) -> tuple[list[np.ndarray], list[int]]:
        """The C functions' work arrays (arg, res, iw, w), a thread's own: the kernel is
        shared by every controller of a process, and ctypes releases the GIL.  Made once
        per thread (allocating them cost about 35 us a call)."""
        local = self._local
        work = getattr(local, "work", None)
        if work is None:
            n_arg, n_res, n_iw, n_w = self._sizes
            bufs = [np.empty(n_arg, np.uintp), np.empty(n_res, np.uintp),
                    np.empty(n_iw, np.int64), np.empty(n_w)]  # fmt: skip
            work = local.work = (bufs, [b.ctypes.data for b in bufs])
        return work

    def raw(
        self, X: np.ndarray, U: np.ndarray, h: float, numbers: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`__call__` (compiled only), in the C layout: A (N, 144), B (N, 12 m).

        Row ``k`` of A and B is the column-major matrix: A_k = A[k].reshape(12, 12).T.
        """
        N, m = X.shape[0], self.m
        X = np.ascontiguousarray(X, dtype=float)
        U = np.ascontiguousarray(U, dtype=float)
        h_arr = np.array([float(h)])
        numbers = np.ascontiguousarray(numbers, dtype=float)
        nxt, A, B = np.empty((N, 12)), np.empty((N, 144)), np.empty((N, 12 * m))
        _bufs, work = self._scratch()
        if self._lib.uv_mpc_intervals(
            N, m, *[a.ctypes.data for a in (X, U, h_arr, numbers, nxt, A, B)], *work
        ):
            raise RuntimeError(f"compiled {self.function.name()}: evaluation failed")
        return nxt, A, B

    def forward(self, A: np.ndarray, B: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``[Phi | c]`` (N + 1, 13, 12) and Gamma (N + 1, N, m, 12) of :meth:`raw`'s A, B, gaps d.

        Each (12,) row of both is a column: ``Phi[k] = phic[k, :12].T``,
        ``c[k] = phic[k, 12]``, ``Gamma[k] = g[k].reshape(N m, 12).T``.
        """
        N, m = d.shape[0], self.m
        phic = np.empty((N + 1, 13, 12))
        phic[0, :12] = np.eye(12)
        phic[0, 12] = 0.0
        g = np.zeros((N + 1, N, m, 12))
        A, B, d = (np.ascontiguousarray(v, dtype=float) for v in (A, B, d))
        ptrs = [a.ctypes.data for a in (A, B, d, phic, g)]
        _bufs, work = self._scratch()
        if self._lib.uv_mpc_forward(N, self.m, *ptrs, *work):
            raise RuntimeError("compiled mpc_forward: evaluation failed")
        return phic, g

    def backward(
        self, A: np.ndarray, q: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """P (N, 12, 12) and w (N, 12) of the backward sweep (A as :meth:`raw`'s).

        q (N, :data:`STAGE_WEIGHTS`) are the stages' weights, y (N, 12) their residuals.
        P's blocks come column-major (transpose them; they are symmetric).
        """
        N = q.shape[0]
        P = np.empty((N, 12, 12))
        w_out = np.empty((N, 12))
        P[N - 1] = _stage_matrices(q[N - 1 :])[0]
        w_out[N - 1] = P[N - 1] @ y[N - 1]
        A, q, y = (np.ascontiguousarray(v, dtype=float) for v in (A, q, y))
        ptrs = [a.ctypes.data for a in (A, q, y, P, w_out)]
        _bufs, work = self._scratch()
        if self._lib.uv_mpc_backward(N, *ptrs, *work):
            raise RuntimeError("compiled mpc_backward: evaluation failed")
        return P, w_out

    def condensed(
        self, B: np.ndarray, P: np.ndarray, w: np.ndarray, phic: np.ndarray, g: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The condensed Hessian's products (N m, N m) and ``[g0 | Gx]`` (N m, 13), Fortran order.

        ``H[i, j] = B_i' P_{i+1} Gamma_{i+1, j}`` (block ``j <= i``, mirrored),
        ``g0[i] = B_i' w_{i+1}``, ``Gx[i] = B_i' P_{i+1} Phi_{i+1}``; B as
        :meth:`raw`'s, P, w as :meth:`backward`'s, phic and g as :meth:`forward`'s.
        """
        N, m = w.shape[0], self.m
        n_u = N * m
        H = np.empty((n_u, n_u))
        rhs = np.empty((n_u, 13), order="F")
        tmp = np.empty(m * (25 + m))
        B, P, w, phic, g = (np.ascontiguousarray(v, dtype=float) for v in (B, P, w, phic, g))
        ptrs = [a.ctypes.data for a in (B, P, w, phic, g, H, rhs, tmp)]
        _bufs, work = self._scratch()
        if self._lib.uv_mpc_condensed(N, m, *ptrs, *work):
            raise RuntimeError("compiled mpc_condensed: evaluation failed")
        return H, rhs

    def simulate(self, x0: np.ndarray, U: np.ndarray, h: float, numbers: np.ndarray) -> np.ndarray:
        """States (N + 1, 12) from ``x0`` under the thrusts ``U`` (N, m), no Jacobians."""
        N = U.shape[0]
        X = np.empty((N + 1, 12))
        X[0] = x0
        if self._lib is None:
            fn = self._maps.get(-N)
            if fn is None:
                fn = self._maps[-N] = self.states.mapaccum("mpc_rollout", N, [0], [0])
            X[1:] = np.asarray(fn(x0, U.T, h, numbers)).T
            return X
        U = np.ascontiguousarray(U, dtype=float)
        h_arr = np.array([float(h)])
        numbers = np.ascontiguousarray(numbers, dtype=float)
        _bufs, work = self._scratch()
        if self._lib.uv_mpc_simulate(
            N, self.m, *[a.ctypes.data for a in (X, U, h_arr, numbers)], *work
        ):
            raise RuntimeError(f"compiled {self.states.name()}: evaluation failed")
        return X

    def riccati(
        self, X: np.ndarray, U: np.ndarray, numbers: np.ndarray, pack: np.ndarray,
        weights: tuple[np.ndarray, int],
    ) -> dict[str, Any]:  # fmt: skip
        """The linearisation at ``X, U`` and the Riccati gains of its QP, in one C call.

        Parameters
        ----------
        X : array (N + 1, 12)
            The iterate's states (the intervals start at the first N).
        U : array (N, m)
        numbers : array
            The model's numbers.
        pack : array (2 N m + 12 (N + 1) + 1,)
            ``u - u^ref`` (N, m), ``u_k - u_{k-1}`` (N, m), the stages' residuals
            ``x_k - r_k`` (N + 1, 12; row 0 unused) and h (s), one after the other.
        weights : (array, int)
            The stages' weights q (N + 1, 13: :data:`STAGE_WEIGHTS`; row 0 unused) then
            ``[r, s]``, and that array's address.

        Returns
        -------
        dict
            ``next`` (N, 12), ``A`` and ``B`` as :meth:`raw`'s, the gaps ``d`` (N, 12),
            the gains ``K`` (N, (12 + m) m: column-major m x (12 + m) blocks) and ``k``
            (N, m) of ``du_k = K_k [dx_k; du_{k-1}] + k_k`` (:func:`_riccati_functions`),
            all views of one block, and ``addresses`` for :meth:`rollout`.
        """
        N, m = U.shape[0], self.m
        nn = 12 + m
        sizes = (12 * N, 144 * N, 12 * m * N, 12 * N, 2 * (nn * nn + nn), m * nn * N, m * N)
        block = np.empty(sum(sizes))
        base = block.ctypes.data
        offsets = [0, *itertools.accumulate(sizes)]
        out = [base + 8 * o for o in offsets[:-1]]
        X = np.ascontiguousarray(X, dtype=float)
        U = np.ascontiguousarray(U, dtype=float)
        numbers = np.ascontiguousarray(numbers, dtype=float)
        at = pack.ctypes.data
        nm = N * m
        ins = [X.ctypes.data, U.ctypes.data, at + 8 * (pack.size - 1), numbers.ctypes.data,
               at, at + 8 * nm, weights[1], at + 16 * nm,
               weights[1] + 8 * STAGE_WEIGHTS * (N + 1)]  # fmt: skip
        _bufs, work = self._scratch()
        if self._lib.uv_mpc_prepare(N, m, *ins, *out, *work):
            raise RuntimeError("compiled mpc_prepare: evaluation failed")
        views = [block[a:b] for a, b in itertools.pairwise(offsets)]
        return {"next": views[0].reshape(N, 12), "A": views[1].reshape(N, 144),
                "B": views[2].reshape(N, 12 * m), "d": views[3].reshape(N, 12),
                "K": views[5].reshape(N, m * nn), "k": views[6].reshape(N, m), "block": block,
                "addresses": (out[5], out[6], out[1], out[2], out[3])}  # fmt: skip

    def rollout(self, e0: np.ndarray, gains: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """The state changes dx (N + 1, 12) and thrust changes du (N, m) of :meth:`riccati`'s
        gains from ``dx_0 = e0``: the unconstrained QP's solution for that state change."""
        N, m = gains["k"].shape[0], self.m
        res = np.empty(12 * (N + 1) + N * m)
        e0 = np.ascontiguousarray(e0, dtype=float)
        at = res.ctypes.data
        if self._lib.uv_mpc_rollout(N, m, e0.ctypes.data, *gains["addresses"], at,
                                    at + 8 * 12 * (N + 1)):  # fmt: skip
            raise RuntimeError("compiled mpc_rollout: evaluation failed")
        return res[: 12 * (N + 1)].reshape(N + 1, 12), res[12 * (N + 1) :].reshape(N, m)

    def __call__(
        self, X: np.ndarray, U: np.ndarray, h: float, numbers: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Next states (N, 12), A (N, 12, 12), B (N, 12, m) of states (N, 12), thrusts (N, m)."""
        N, m = X.shape[0], self.m
        if self._lib is None:
            fn = self._maps.get(N)
            if fn is None:
                fn = self._maps[N] = self.function.map("mpc_linearise", "serial", N,
                                                       [2, 3], [])  # fmt: skip
            nxt, A, B = fn(X.T, U.T, h, numbers)
            return (np.asarray(nxt).T,
                    np.asarray(A).reshape(12, N, 12).transpose(1, 0, 2),
                    np.asarray(B).reshape(12, N, m).transpose(1, 0, 2))  # fmt: skip
        nxt, A, B = self.raw(X, U, h, numbers)
        # column-major blocks: A_k = A[k].reshape(12, 12, order="F")
        return (nxt, A.reshape(N, 12, 12).transpose(0, 2, 1).copy(),
                B.reshape(N, m, 12).transpose(0, 2, 1).copy())  # fmt: skip


_KERNELS: BoundedCache[IntervalKernel] = BoundedCache(16)


def _kernel_for(model: VehicleModel, substeps: int, compiled: bool | None) -> IntervalKernel:
    """One :class:`IntervalKernel` per (structure, sub-steps, compiled) in a process."""
    key = (model.parametric.structure, substeps, compiled)

    def build() -> IntervalKernel:
        sub = _substep_function(model)
        interval = _interval_function(model, substeps, sub)
        return IntervalKernel(interval, compiled, _states_function(sub, substeps))

    return _KERNELS.get(key, build)


class NonlinearMPC:
    """NMPC of a vehicle toward a :class:`~uv_casadi.control.Reference` (see the module docstring).

    Parameters
    ----------
    model : VehicleModel
        The controller's model (its numbers, not the plant's); its terms
        must include ``current``.  It runs on the model's Euler twin.
    reference : Reference
        What to aim at (:meth:`Reference.hold`, :meth:`Reference.track`).
    options : MpcOptions, optional
        Or keyword arguments of :class:`MpcOptions`.
    **kwargs
        Fields of :class:`MpcOptions` (when ``options`` is not given).

    Examples
    --------
    >>> mpc = NonlinearMPC(build_model(terms="full"), Reference.hold([1, 0, 0, 0, 0, 0]))
    >>> step = mpc.control(0.0, x_hat, current=np.zeros(3))
    >>> step.thrust
    """

    def __init__(
        self,
        model: VehicleModel,
        reference: Reference,
        options: MpcOptions | None = None,
        **kwargs: Any,
    ) -> None:
        check_instance("model", model, VehicleModel, "build one with build_model")
        check_instance("reference", reference, Reference, "Reference.hold(...) or .track(...)")
        if options is None:
            options = MpcOptions(**kwargs)
        elif kwargs:
            raise InputError("options", f"give MpcOptions or keywords, not both ({sorted(kwargs)})")
        check_instance("options", options, MpcOptions)
        if "current" not in model.structure.terms:
            raise InputError(
                "model", f"must include the 'current' term (its terms: {model.structure.terms})"
            )
        if model.structure.lag:
            raise InputError(
                "model", "must have no thruster lag (the controller's thrust is its state's input)"
            )
        self.model = model
        self.euler = model.with_kinematics("euler")
        self.reference = reference
        self.options = options
        opts = options
        m, N = model.n_thrusters, opts.intervals
        if reference.thrusts.shape[1] != m:
            raise InputError(
                "reference", f"has {reference.thrusts.shape[1]} thrusters, the model {m}"
            )
        self.n_thrusters = m
        lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), (m,)) for v in
                  (opts.thrust_min, opts.thrust_max))  # fmt: skip
        vlo, vhi = (np.asarray(b, dtype=float) for b in model.params.thrust_bounds)
        self.thrust_min = np.maximum(lo, vlo)
        self.thrust_max = np.minimum(hi, vhi)
        if np.any(self.thrust_min > self.thrust_max):
            raise InputError(
                "thrust_min", f"leaves no thrust within the vehicle's saturation {vlo}..{vhi} N"
            )
        self._kernel = _kernel_for(self.euler, opts.substeps, opts.compiled)
        self._own_numbers = np.array(self.euler.numbers, dtype=float)
        self._numbers = self._own_numbers.copy()
        self._own_p = np.array(self.euler.p, dtype=float)
        self._p = self._own_p.copy()
        self._current_slice = self.euler.parametric.derived.slice_of("current")
        layout = self.euler.parametric.layout
        self._structural = np.array(layout.indices(STRUCTURAL_PARAMS))
        self._position_cov: np.ndarray | None = None  # exact until set_position_covariance
        self._q_cache: tuple[Any, np.ndarray] | None = None  # stage_weights' last
        # weights, stage by stage (stages 1..N; the last times terminal_factor): the
        # diagonal, and the across weight's scale (its matrix turns with the reference)
        q = np.concatenate([opts.weight("position", 3), opts.weight("attitude", 3),
                            opts.weight("velocity", 3), opts.weight("rate", 3)])  # fmt: skip
        scale = np.ones(N)
        scale[-1] = opts.terminal_factor
        self._q_diag = scale[:, None] * q
        self._q_across = scale * float(opts.weight("across", 1)[0])
        self._r = float(opts.weight("thrust", 1)[0])
        self._s = float(opts.weight("thrust_rate", 1)[0])
        # the Riccati recursion's stage weights (stage 0's unused) then [r, s], and its address
        weights = np.zeros(STAGE_WEIGHTS * (N + 1) + 2)
        weights[STAGE_WEIGHTS:-2] = self.stage_weights(np.zeros((N + 1, 12))).ravel()
        weights[-2:] = self._r, self._s
        self._riccati_weights = (weights, weights.ctypes.data)
        # difference operator on the stacked thrusts: (D u)_k = u_k - u_{k-1}
        n_u = m * N
        D = np.eye(n_u) - np.eye(n_u, k=-m)
        self._D = D
        self._DtD = D.T @ D
        self._RS = self._r * np.eye(n_u) + self._s * self._DtD  # the Hessian's thrust terms
        self._eye = np.eye(n_u)
        self._lbx_all = np.tile(self.thrust_min, N)
        self._ubx_all = np.tile(self.thrust_max, N)
        # the horizon's times from its start, opts.interval * [0, 1, ..., N] (s)
        self._offsets = opts.interval * np.arange(N + 1)
        # no bound is a zero: np.minimum(np.maximum(U, lo), hi) is np.clip to the bit (they
        # differ only in the sign of a zero at a bound of zero)
        self._clip_by_min_max = bool(np.all(self.thrust_min != 0) and np.all(self.thrust_max != 0))
        n_rows = 0
        if opts.depth_window is not None:
            n_rows += N
        if opts.rate_max is not None:
            n_rows += n_u
        n_rows += N * len(opts.obstacles)
        self._n_rows = n_rows
        qp = {"h": ca.Sparsity.dense(n_u, n_u), "a": ca.Sparsity.dense(n_rows, n_u)}
        qp_opts: dict[str, Any] = {"error_on_fail": False}
        if opts.qp_solver == "qpoases":
            qp_opts.update({"printLevel": "none", "sparse": False, "nWSR": 20 * n_u})
        self._qp = ca.conic("mpc_qp", opts.qp_solver, qp, qp_opts)
        self._hull = float(model.params.hull_radius) + opts.clearance
        self.reset()

    # -- state of a run ------------------------------------------------------------
    def reset(self, thrust0: Any = None) -> NonlinearMPC:
        """Forget the previous solution (a new run); ``thrust0``: the thrust applied before (N)."""
        m = self.n_thrusters
        self._u_prev = np.zeros(m) if thrust0 is None else check_vector("thrust0", thrust0, m)
        self._X: np.ndarray | None = None
        self._U: np.ndarray | None = None
        self._t: float | None = None
        self._prepared: dict[str, Any] | None = None
        self._current: np.ndarray | None = None
        self._heading_current = np.zeros(3)
        self._facing = False  # the held heading faced the current at the last step
        self._binding = False  # a bound bound at the last QP
        self.n_flagged = 0
        return self

    @property
    def params(self) -> np.ndarray:
        """The parameter vector ``p`` the controller's numbers are derived from (a copy): the
        model's own, or the last :meth:`set_params`'s."""
        return self._p.copy()

    def set_params(self, p: Any) -> None:
        """Take the vehicle's numbers from ``p`` from the next step on (an adaptive controller).

        ``p`` is a parameter vector of the controller's model
        (:func:`~uv_casadi.model.vector.parameter_layout`), e.g. an estimator's
        ``params_estimate_``: the numbers of the NLP are derived from it (one
        call of ``derive_numbers``; the compiled problem is the same, only its
        inputs change).  The current stays the estimator's.  Its structure must
        be the model's: the entries
        :data:`~uv_casadi.model.vector.STRUCTURAL_PARAMS` (the thrust lag, the
        saturation, the thrust directions, the centre of gravity) equal to the
        model's own.  The numbers stay until the next call (:meth:`reset` keeps
        them; ``set_params(mpc.model.p)`` goes back to the model's);
        :func:`~uv_casadi.control.closed_loop` with an estimator of the numbers
        sets them at every step and puts back :attr:`params` after the run.

        Raises
        ------
        InputError
            On a ``p`` of another length, a non-finite entry, or another structure.
        """
        par = self.euler.parametric
        arr = par.layout.check(p, "p")
        own = self._own_p
        idx = self._structural
        changed = idx[arr[idx] != own[idx]]
        if changed.size:
            i = int(changed[0])
            raise InputError(
                "p",
                f"must keep the model's structure ({', '.join(STRUCTURAL_PARAMS)}); its "
                f"{par.layout.names()[i]} is {float(arr[i])!r}, the model's {float(own[i])!r}: "
                "build another controller for another structure",
            )
        numbers = np.asarray(par.derive_numbers(arr), dtype=float).reshape(-1)
        bad = ~np.isfinite(numbers) & np.isfinite(self._own_numbers)  # (unbounded thrusts: inf)
        if bad.any():
            raise InputError("p", "gives numbers that are not finite (a mass or an inertia of 0?)")
        self._numbers = numbers
        self._p = arr.copy()

    @property
    def position_covariance(self) -> np.ndarray | None:
        """The horizontal position estimate's covariance (2, 2) (m^2) the ``across`` weight is
        scaled by (:data:`ACROSS_SPREAD`), a copy; ``None``: taken as exact."""
        return None if self._position_cov is None else self._position_cov.copy()

    def set_position_covariance(self, cov: Any) -> None:
        """How well the position is known, from the next step on: it scales the ``across`` weight.

        Parameters
        ----------
        cov : array (2, 2) or None
            Covariance (m^2) of the estimate's [north, east] position, e.g. an
            estimator's ``covariance_[:2, :2]``; ``None`` (the default of a new
            controller): exact, the whole ``across`` weight.  Stage ``k``'s
            ``across`` weight is divided by ``1 + n_k' cov n_k /
            ACROSS_SPREAD**2`` (:data:`ACROSS_SPREAD`), ``n_k`` across the
            reference's heading there.  :func:`~uv_casadi.control.closed_loop`
            sets it at every step from its estimator and puts the previous value
            back after the run; :meth:`reset` keeps it.

        Raises
        ------
        InputError
            On another shape, a non-finite entry, a negative variance, an
            asymmetric matrix or one that is not positive semi-definite.
        """
        if cov is None:
            self._position_cov = None
            return
        try:
            arr = np.array(cov, dtype=float)
        except (TypeError, ValueError):
            raise InputError("cov", f"must be a 2 x 2 covariance (m^2), got {cov!r}") from None
        if arr.shape != (2, 2):
            raise InputError("cov", f"must be a 2 x 2 covariance (m^2), got shape {arr.shape}")
        # checked on plain floats: closed_loop sets it at every step (numpy's isclose and
        # isfinite on four numbers cost most of 38 us a call)
        (vn, ne), (en, ve) = arr.tolist()
        if not all(math.isfinite(v) for v in (vn, ne, en, ve)) or vn < 0 or ve < 0:
            raise InputError("cov", f"must be finite with variances >= 0, got {arr.tolist()}")
        if abs(ne - en) > 1e-15 + 1e-9 * abs(en):
            raise InputError("cov", f"must be symmetric, got {arr.tolist()}")
        off = 0.5 * (ne + en)
        if off * off > vn * ve * (1.0 + 1e-9) + 1e-30:
            raise InputError(
                "cov", f"must be positive semi-definite (a covariance), got {arr.tolist()}"
            )
        arr[0, 1] = arr[1, 0] = off
        self._position_cov = arr

    @property
    def heading_current(self) -> np.ndarray | None:
        """The current (NED, m/s) the held heading faced at the last step (zeros: none)."""
        return None if self._current is None else self._heading_current.copy()

    @property
    def filtered_current(self) -> np.ndarray | None:
        """The current (NED, m/s) the model used at the last step (the filtered estimate)."""
        return None if self._current is None else self._current.copy()

    @property
    def solution(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last predicted (states (N + 1, 12), thrusts (N, m)); None before the first step."""
        if self._X is None or self._U is None:
            return None
        return self._X.copy(), self._U.copy()

    # -- the two phases ------------------------------------------------------------
    def _guess(self, t: float, current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The previous solution shifted to the grid from ``t``, or the reference."""
        opts = self.options
        grid = t + self._offsets
        if self._X is None or self._U is None or self._t is None:
            _, U = self.reference.sample(grid, current)
            return np.zeros((grid.size, 12)), U  # states from the estimate at the feedback
        old = self._t + self._offsets
        prev = self._X
        # linear interpolation of every state at once (np.interp's formula, ends held)
        j = np.searchsorted(old, grid, side="right") - 1
        np.maximum(j, 0, out=j)
        np.minimum(j, opts.intervals - 1, out=j)
        lo = np.take(prev, j, axis=0)
        slope = np.take(prev, j + 1, axis=0) - lo
        slope /= (old[j + 1] - old[j])[:, None]
        X = slope * (grid - old[j])[:, None]
        X += lo
        if grid[0] <= old[0]:  # the grids increase: only their first times can be before
            X[grid <= old[0]] = prev[0]
        if grid[-1] >= old[-1]:
            X[grid >= old[-1]] = prev[-1]
        U = np.take(self._U, j[:-1], axis=0)
        return X, U

    def _simulate(self, x0: np.ndarray, U: np.ndarray, numbers: np.ndarray) -> np.ndarray:
        """States from ``x0`` under the thrusts ``U`` (N, m) through the shooting map."""
        with np.errstate(over="ignore", invalid="ignore"):
            return self._kernel.simulate(x0, U, self.options.interval, numbers)

    def stage_weights(self, ref_X: np.ndarray) -> np.ndarray:
        """The state weights of stages 1..N along a reference (N, :data:`STAGE_WEIGHTS`).

        Row ``k - 1`` is stage ``k``'s weight matrix ``Q_k`` (the last times
        ``terminal_factor``): its diagonal (the ``position``, ``attitude``,
        ``velocity`` and ``rate`` weights) with the ``across`` weight ``a`` added
        on the horizontal position across the reference's yaw ``psi_k``
        (``a n n'``, ``n = (-sin psi_k, cos psi_k)``: ``a sin^2`` north, ``a cos^2``
        east), then its north-east entry ``-a sin psi_k cos psi_k``; ``a`` is
        ``across / (1 + n' C n / ACROSS_SPREAD**2)`` for the position covariance
        ``C`` of :meth:`set_position_covariance` (``across`` where it is ``None``).

        Parameters
        ----------
        ref_X : array (N + 1, 12)
            The reference's states at the horizon's nodes (row 0 unused).

        Returns
        -------
        numpy.ndarray, shape (N, 13)
            Read-only (the last one is kept for the next call with the same headings
            and covariance: a step's iterations ask for it again and again).
        """
        N = self.options.intervals
        a = self._q_across
        psi = np.asarray(ref_X, dtype=float)[1 : N + 1, 5]
        C = self._position_cov
        key = (psi.tobytes(), None if C is None else C.tobytes()) if a.any() else None
        cached = self._q_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        q = np.zeros((N, STAGE_WEIGHTS))
        q[:, :12] = self._q_diag
        if key is not None:
            sn, cs = np.sin(psi), np.cos(psi)
            if C is not None:  # an offset within the estimate's spread is not worth a turn
                var = C[0, 0] * sn * sn - 2.0 * C[0, 1] * sn * cs + C[1, 1] * cs * cs
                var = np.maximum(var, 0.0)  # >= 0 but for rounding: C is semi-definite
                a = a / (1.0 + var / ACROSS_SPREAD**2)
            q[:, 0] += a * sn * sn
            q[:, 1] += a * cs * cs
            q[:, 12] = -a * sn * cs
        q.flags.writeable = False
        self._q_cache = (key, q)
        return q

    def _cost(self, X: np.ndarray, U: np.ndarray, ref_X: np.ndarray, ref_U: np.ndarray) -> float:
        """The tracking objective of states (N + 1, 12) and thrusts (N, m)."""
        ref_X = ref_X.copy()
        for j in (3, 5):
            ref_X[:, j] -= ref_X[0, j] - unwrap_near(ref_X[0, j], X[0, j])
        E = X[1:] - ref_X[1:]
        q = self.stage_weights(ref_X)
        u = U.reshape(-1)
        b = np.zeros_like(u)
        b[: self.n_thrusters] = self._u_prev
        du = self._D @ u - b
        state = np.sum(q[:, :12] * E * E) + 2.0 * np.sum(q[:, 12] * E[:, 0] * E[:, 1])
        return float(state + self._r * np.sum((u - ref_U.reshape(-1)) ** 2)
                     + self._s * (du @ du))  # fmt: skip

    def _linearise(
        self, X: np.ndarray, U: np.ndarray, numbers: np.ndarray, raw: Any = None
    ) -> dict[str, Any]:
        """Shooting gaps, Jacobians and the forward sensitivities of the states to the thrusts.

        ``Phi[k] = d x_k / d e0``, ``c[k]`` the state change the gaps make and
        ``Gam[k] = d x_k / d u`` (block-lower-triangular) follow one recursion,
        ``[Phi | c | Gam]_{k+1} = A_k [Phi | c | Gam]_k + [0 | d_k | B_k in block k]``,
        carried as one (12, 13 + m N) array per stage: one product per interval.
        ``raw``: :meth:`IntervalKernel.raw`'s outputs at ``X, U``, if already computed.
        """
        N, m = self.options.intervals, self.n_thrusters
        kern = self._kernel
        if kern.is_compiled:  # the recursion in C; every array below a view of its blocks
            if raw is None:
                raw = kern.raw(X[:-1], U, self.options.interval, numbers)
            nxt, A_raw, B_raw = raw
            d = nxt - X[1:]  # (N, 12): the shooting gaps
            phic, g = kern.forward(A_raw, B_raw, d)
            return {"A": A_raw.reshape(N, 12, 12).transpose(0, 2, 1), "A_raw": A_raw,
                    "B_raw": B_raw, "phic": phic, "g": g, "Bt": B_raw.reshape(N, m, 12), "d": d,
                    "Phi": phic[:, :12].transpose(0, 2, 1), "c": phic[:, 12],
                    "Gam": g.reshape(N + 1, N * m, 12).transpose(0, 2, 1),
                    "gap": float(np.abs(d).max())}  # fmt: skip
        nxt, A, B = kern(X[:-1], U, self.options.interval, numbers)
        d = nxt - X[1:]  # (N, 12): the shooting gaps
        S = np.zeros((N + 1, 12, 13 + m * N))
        S[0, :, :12] = np.eye(12)
        # a diverged iterate may overflow here; prepare() sees its gap and reseeds it
        with np.errstate(over="ignore", invalid="ignore"):
            for k in range(N):
                width = 13 + k * m  # the columns of stage k that can be non-zero
                np.matmul(A[k], S[k, :, :width], out=S[k + 1, :, :width])
                S[k + 1, :, 12] += d[k]
                S[k + 1, :, width : width + m] = B[k]
        return {"A": A, "Bt": B.transpose(0, 2, 1), "d": d, "Phi": S[:, :, :12],
                "c": S[:, :, 12], "Gam": S[:, :, 13:], "gap": float(np.abs(d).max())}  # fmt: skip

    def prepare(self, t: float, current: Any = None, current_std: Any = None) -> None:
        """Preparation phase at control time ``t`` (s): shift, linearise, condense.

        ``current`` is the estimated current (NED, m/s) the model uses;
        ``current_std`` its standard deviations (m/s): the held heading turns
        to face the current once the estimate lies three standard deviations
        from still water (``hypot(c_n / sd_n, c_e / sd_e) > 3``,
        ``HEADING_ACCEPT_SIGMAS``) and its horizontal speed exceeds the
        reference's ``current_threshold``, since nearer it is
        indistinguishable from the model's own error, and turns back to the
        target's heading only within two (``HEADING_RELEASE_SIGMAS``, or
        below two thirds of the threshold): at rest the estimate's
        spread grows, and a single threshold made the reference jump by up to
        180 deg and back as the speed crossed it.  The three standard
        deviations are the estimator's own statement: its estimate as it
        arrives against its spread; the speed, the model's current and the
        held heading's direction are the estimate through the
        ``current_filter``.  (Until 2026-12-25 the filtered estimate was held
        against the spread of the latest: at the end of a transit the filter
        still carried the transit's spurious current, 25 mm/s where the
        estimate had fallen to 13, while the spread had shrunk, and the hull
        turned into still water for 16 s.  The speed stays the filtered one:
        of the latest, the plain filter's transient spurious currents
        crossed 0.04 m/s and 6 of 100 still-water plants turned, with the
        default sensors.)
        """
        wall0 = time.perf_counter()
        c = np.zeros(3) if current is None else np.asarray(current, dtype=float).reshape(3)
        raw = c  # the estimator's own, against its spread (not written to)
        tau = self.options.current_filter
        if self._current is None or self._t is None or tau == 0:
            self._current = c.copy()
        else:  # the estimate through a first-order filter: a current is slow, its estimate not
            alpha = 1.0 - np.exp(-max(float(t) - self._t, 0.0) / tau)
            self._current = self._current + alpha * (c - self._current)
        c = self._current.copy()
        speed = float(np.hypot(c[0], c[1]))  # the water's speed: the filtered estimate's
        threshold = self.reference.threshold
        if self._facing:  # the same hysteresis on the speed as on the spread
            threshold *= HEADING_RELEASE_SIGMAS / HEADING_ACCEPT_SIGMAS
        strong = speed > threshold
        if current_std is not None:
            sd = np.full(3, np.inf)  # a component not given is not known
            given = np.asarray(current_std, dtype=float).reshape(-1)[:3]
            sd[: given.size] = given
            # turn into it beyond three standard deviations from still water, back within two
            k = HEADING_RELEASE_SIGMAS if self._facing else HEADING_ACCEPT_SIGMAS
            strong = strong and _sigmas_from_still(raw[:2], sd[:2]) > k
        self._facing = strong
        heading = c.copy() if strong else np.zeros(3)
        self._heading_current = heading
        numbers = self._numbers.copy()
        numbers[self._current_slice] = c
        X, U = self._guess(float(t), heading)
        # the decision is made (the hysteresis above): the reference takes it as it is
        ref_X, ref_U = self.reference.sample(t + self._offsets, heading, float(X[0, 5]), 0.0)
        cond = self._subproblem(X, U, ref_X, ref_U, numbers)
        gap = cond["lin"]["gap"]
        reseeded = self._X is not None and not (math.isfinite(gap) and gap <= GAP_RESEED)
        if reseeded:  # the iterate left the model: its states from its first node, afresh
            # (the fallback of a failed step; the feedback phase searches from the state
            # that arrives, so no subproblem is built at these states)
            x0 = X[0] if np.isfinite(X[0]).all() else ref_X[0]
            X = self._simulate(x0, U, numbers)
            if not np.isfinite(X).all():
                X = self._simulate(ref_X[0], ref_U, numbers)
        self._prepared = {
            "t": float(t), "current": c, "numbers": numbers, "X": X, "U": U,
            "ref_X": ref_X, "ref_U": ref_U, "first": self._X is None, "lin": cond,
            "reseeded": reseeded, "time": time.perf_counter() - wall0,
        }  # fmt: skip

    @staticmethod
    def _unwrapped(ref_X: np.ndarray, X: np.ndarray) -> np.ndarray:
        """The reference's angles on the same turn as the iterate's (a copy)."""
        ref_X = ref_X.copy()
        for j in (3, 5):
            r0 = float(ref_X[0, j])
            ref_X[:, j] -= r0 - _unwrap_scalar(r0, float(X[0, j]))
        return ref_X

    def _subproblem(
        self, X: np.ndarray, U: np.ndarray, ref_X: np.ndarray, ref_U: np.ndarray,
        numbers: np.ndarray,
    ) -> dict[str, Any]:  # fmt: skip
        """The QP of an SQP iteration at ``X, U``: its Riccati gains where that is enough.

        Compiled and without constraint rows (no depth window, rate bound or
        obstacle), the unconstrained minimiser comes from the Riccati
        recursion (:func:`_riccati_functions`, O(N) in the intervals, where the
        condensing and its Cholesky factorisation are O(N^2) and O(N^3)); the
        condensed problem (:meth:`_condense`) is built only when that
        minimiser leaves a thrust bound (:meth:`_full`), or at once where a bound
        bound at the last QP (a saturated manoeuvre: the minimiser would likely be
        discarded).
        """
        kern = self._kernel
        if not kern.is_compiled or self._n_rows or self._binding:
            return self._condense(X, U, ref_X, ref_U, numbers)
        opts = self.options
        N, m = opts.intervals, self.n_thrusters
        nm = N * m
        ref_X = self._unwrapped(ref_X, X)
        pack = np.empty(2 * nm + 12 * (N + 1) + 1)  # u - u_ref, u_k - u_{k-1}, x_k - r_k, h
        ua, ub = pack[:nm].reshape(N, m), pack[nm : 2 * nm].reshape(N, m)
        y = pack[2 * nm : -1].reshape(N + 1, 12)
        np.subtract(U, ref_U, out=ua)
        np.subtract(U[0], self._u_prev, out=ub[0])
        np.subtract(U[1:], U[:-1], out=ub[1:])
        y[0] = 0.0
        np.subtract(X[1:], ref_X[1:], out=y[1:])
        pack[-1] = opts.interval
        if self._q_across.any():  # the across weight turns with the reference's heading
            self._riccati_weights[0][STAGE_WEIGHTS:-2] = self.stage_weights(ref_X).ravel()
        gains = self._kernel.riccati(X, U, numbers, pack, self._riccati_weights)
        d = gains["d"]
        return {
            "riccati": gains, "raw": (gains["next"], gains["A"], gains["B"]), "d": d,
            "finite": bool(np.isfinite(gains["K"]).all() and np.isfinite(gains["k"]).all()),
            "lin": {"gap": float(np.abs(d).max())}, "args": (X, U, ref_X, ref_U, numbers),
            "full": None, "rollout": None,
        }  # fmt: skip

    def _full(self, cond: dict[str, Any]) -> dict[str, Any]:
        """The condensed problem of a :meth:`_subproblem` (itself when it is one already)."""
        if "riccati" not in cond:
            return cond
        if cond["full"] is None:
            X, U, ref_X, ref_U, numbers = cond["args"]
            cond["full"] = self._condense(X, U, ref_X, ref_U, numbers, raw=cond["raw"])
        full: dict[str, Any] = cond["full"]
        return full

    def _state_change(self, cond: dict[str, Any], e0: np.ndarray, du: np.ndarray) -> np.ndarray:
        """``Phi e0 + Gamma du + c`` (N + 1, 12): the linearised states' change for ``e0, du``."""
        done = cond.get("rollout")
        if done is not None and done[0] is du:  # the Riccati minimiser's own
            dx: np.ndarray = done[1]
            return dx
        lin = self._full(cond)["lin"]
        out: np.ndarray = lin["Phi"] @ e0 + lin["Gam"] @ du + lin["c"]
        return out

    def _condense(
        self, X: np.ndarray, U: np.ndarray, ref_X: np.ndarray, ref_U: np.ndarray,
        numbers: np.ndarray, raw: Any = None,
    ) -> dict[str, Any]:  # fmt: skip
        opts = self.options
        N, m = opts.intervals, self.n_thrusters
        ref_X = self._unwrapped(ref_X, X)  # angles of the reference on the iterate's turn
        lin = self._linearise(X, U, numbers, raw)
        A, Phi, Gam = lin["A"], lin["Phi"], lin["Gam"]
        Q = self.stage_weights(ref_X)  # stage k + 1's weights in row k
        y = X[1:] + lin["c"][1:] - ref_X[1:]  # (N, 12): the state residuals at e0 = 0, du = 0
        # backward: P_k = Q_k + A_k' P_{k+1} A_k (the cost-to-go of a state change at
        # stage k) and w_k = Q_k y_k + A_k' w_{k+1}; then row block i of the condensed
        # Hessian is B_i' P_{i+1} Gamma_{i+1} (left of the diagonal), of the gradient
        # B_i' w_{i+1}, of d gradient / d e0 B_i' P_{i+1} Phi_{i+1}
        n_u = m * N
        # the backward sweep is the only sequential part: P_{i+1}, w_{i+1} for every i
        if self._kernel.is_compiled:  # in C: the sweep, then the products of every block
            P, w = self._kernel.backward(lin["A_raw"], Q, y)
            H, rhs = self._kernel.condensed(lin["B_raw"], P, w, lin["phic"], lin["g"])
        else:
            P = np.empty((N, 12, 12))
            w = np.empty((N, 12))
            QM = _stage_matrices(Q)
            P[N - 1] = QM[N - 1]
            w[N - 1] = QM[N - 1] @ y[N - 1]
            for i in range(N - 1, 0, -1):
                Ai = A[i]
                P[i - 1] = Ai.T @ P[i] @ Ai + QM[i - 1]
                w[i - 1] = QM[i - 1] @ y[i - 1] + Ai.T @ w[i]
            Bt = lin["Bt"]  # (N, m, 12)
            BtP = np.matmul(Bt, P)  # row blocks i: B_i' P_{i+1}
            L = np.matmul(BtP, Gam[1:]).reshape(n_u, n_u)  # block-lower: Gam_{i+1} ends at i
            rhs = np.empty((n_u, 13), order="F")  # [g0 | Gx]
            rhs[:, 0] = np.matmul(Bt, w[:, :, None]).reshape(n_u)
            rhs[:, 1:] = np.matmul(BtP, Phi[1:]).reshape(n_u, 12)
            H = L + L.T  # the diagonal blocks doubled, and made symmetric by halving them
            diag = np.arange(N)
            Hv = H.reshape(N, m, N, m)
            Hv[diag, :, diag, :] *= 0.5
        H += self._RS
        g0, Gx = rhs[:, 0], rhs[:, 1:]
        u_bar = U.reshape(-1)
        b = np.zeros(n_u)
        b[:m] = self._u_prev
        g0 += self._r * (u_bar - ref_U.reshape(-1)) + self._s * (self._D.T @ (self._D @ u_bar - b))
        k0: np.ndarray | None = None
        K: np.ndarray | None = None
        finite = bool(np.isfinite(H).all() and np.isfinite(g0).all())
        if finite:
            chol, info = _POTRF(H, lower=1, clean=0)
            if info == 0:
                sol, info = _POTRS(chol, rhs, lower=1)
                if info == 0:
                    k0, K = -sol[:, 0], -sol[:, 1:]
        rows: list[np.ndarray] = []
        lo: list[np.ndarray] = []
        hi: list[np.ndarray] = []
        rows_x: list[np.ndarray] = []  # how each row's value moves with e0
        if opts.depth_window is not None:
            zrows = lin["Gam"][1:, 2, :]
            zval = X[1:, 2] + lin["c"][1:, 2]
            rows.append(zrows)
            rows_x.append(lin["Phi"][1:, 2, :])
            lo.append(opts.depth_window[0] - zval)
            hi.append(opts.depth_window[1] - zval)
        if opts.rate_max is not None:
            lim = opts.rate_max * opts.interval
            du = self._D @ u_bar - b
            rows.append(self._D)
            rows_x.append(np.zeros((m * N, 12)))
            lo.append(-lim - du)
            hi.append(lim - du)
        for ox, oy, oz, rad in opts.obstacles:
            centre = np.array([ox, oy, oz])
            pos = X[1:, 0:3] + lin["c"][1:, 0:3]
            diff = pos - centre
            dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-9)
            normal = diff / dist[:, None]
            rows.append(np.einsum("kj,kju->ku", normal, lin["Gam"][1:, 0:3, :]))
            rows_x.append(np.einsum("kj,kjx->kx", normal, lin["Phi"][1:, 0:3, :]))
            lo.append(rad + self._hull - dist)
            hi.append(np.full(N, np.inf))
        A_rows = np.vstack(rows) if rows else np.zeros((0, m * N))
        return {
            "H": H, "g0": g0, "Gx": Gx, "k0": k0, "K": K, "lin": lin, "finite": finite,
            "A": A_rows, "A_x": np.vstack(rows_x) if rows_x else np.zeros((0, 12)),
            "lba": np.concatenate(lo) if lo else np.zeros(0),
            "uba": np.concatenate(hi) if hi else np.zeros(0),
            "ref_X": ref_X,
        }  # fmt: skip

    def _qp_step(self, cond: dict[str, Any], U: np.ndarray, e0: np.ndarray) -> tuple[Any, bool]:
        m = self.n_thrusters
        u_bar = U.reshape(-1)
        lbx = self._lbx_all - u_bar
        ubx = self._ubx_all - u_bar
        if "riccati" in cond:  # no constraint rows: the Riccati minimiser, if it keeps the bounds
            if cond["finite"]:
                dx, du_mat = self._kernel.rollout(e0, cond["riccati"])
                du = du_mat.reshape(-1)
                tol = 1e-9
                if np.isfinite(du).all() and (du >= lbx - tol).all() and (du <= ubx + tol).all():
                    cond["rollout"] = (du, dx)
                    self._binding = False
                    return du, True
            cond = self._full(cond)
        if not cond["finite"]:
            return np.zeros(m * self.options.intervals), False
        shift = cond["A_x"] @ e0
        if cond["k0"] is not None:  # the unconstrained minimiser, if it keeps every bound
            du = cond["k0"] + cond["K"] @ e0
            tol = 1e-9
            if np.all(du >= lbx - tol) and np.all(du <= ubx + tol):
                if not cond["A"].shape[0]:
                    self._binding = False
                    return du, True
                row = cond["A"] @ du
                if np.all(row >= cond["lba"] - shift - tol) and np.all(
                    row <= cond["uba"] - shift + tol
                ):
                    self._binding = False
                    return du, True
        self._binding = True
        g = cond["g0"] + cond["Gx"] @ e0
        res = self._qp(h=cond["H"], g=g, a=cond["A"], lba=cond["lba"] - shift,
                       uba=cond["uba"] - shift, lbx=lbx, ubx=ubx)  # fmt: skip
        ok = bool(self._qp.stats().get("success", False))
        if not ok and cond["k0"] is None:
            # H not positive definite in floating point: sensitivities grown to ~1e8 (a
            # wild iterate of the line search) leave H at ~1e16 and its smallest
            # eigenvalues rounding noise of either sign, and whether the QP solver copes
            # is chance.  Again with the noise's scale on the diagonal (1e-12 of the largest).
            H = cond["H"] + QP_REGULARISATION * np.abs(np.diag(cond["H"])).max() * self._eye
            res = self._qp(h=H, g=g, a=cond["A"], lba=cond["lba"] - shift,
                           uba=cond["uba"] - shift, lbx=lbx, ubx=ubx)  # fmt: skip
            ok = bool(self._qp.stats().get("success", False))
        du = np.asarray(res["x"], dtype=float).reshape(-1)
        if not ok or not np.all(np.isfinite(du)):
            return np.zeros(m * self.options.intervals), False
        return du, True

    def feedback(self, x_hat: Any) -> MpcStep:
        """Feedback phase: the thrust for the estimated state ``x_hat`` (12,) at the prepared t."""
        if self._prepared is None:
            raise RuntimeError("call prepare(t, current) before feedback(x_hat)")
        prep = self._prepared
        self._prepared = None
        wall0 = time.perf_counter()
        opts = self.options
        N, m = opts.intervals, self.n_thrusters
        x_hat = np.array(x_hat, dtype=float).reshape(-1)[:12]
        X, U, cond = prep["X"], prep["U"], prep["lin"]
        # from a guess (the first step, or after a failure), after a reseed and with
        # "sqp": Gauss-Newton on the states the thrusts give, with a backtracking line
        # search on the cost (full Newton steps from far-off states oscillate between the
        # bounds, and an RTI that left the model once would leave it again); the RTI
        # takes the one full step of multiple shooting
        searching = prep["first"] or prep["reseeded"] or opts.method == "sqp"
        for i in (3, 4, 5):  # unwrap_near of each angle (its float twin, to the bit)
            x_hat[i] = _unwrap_scalar(float(x_hat[i]), float(X[0, i]))
        J = np.inf
        if searching:
            X = self._simulate(x_hat, U, prep["numbers"])
            cond = self._subproblem(X, U, prep["ref_X"], prep["ref_U"], prep["numbers"])
            J = self._cost(X, U, prep["ref_X"], prep["ref_U"])
        budget = opts.first_iterations if prep["first"] else (
            1 if opts.method == "rti" and not prep["reseeded"] else opts.max_iterations
        )  # fmt: skip
        tolerance = opts.tolerance
        if prep["first"] or prep["reseeded"]:  # from a guess: further
            tolerance = min(tolerance, FIRST_STEP_TOLERANCE)
        status = STATUS_OK
        iterations = 0
        fallback_U = U
        converged = False
        while iterations < budget:
            e0 = x_hat - X[0]
            du, ok = self._qp_step(cond, U, e0)
            iterations += 1
            if not ok:
                status = "qp_failed"
                break
            if searching:  # damped: the states the thrusts give, the cost made to fall
                du_mat = du.reshape(N, m)
                alpha, accepted = 1.0, False
                while alpha > 1e-3:
                    U_try = U + alpha * du_mat
                    X_try = self._simulate(x_hat, U_try, prep["numbers"])
                    J_try = self._cost(X_try, U_try, prep["ref_X"], prep["ref_U"])
                    if np.isfinite(J_try) and J_try <= J:
                        accepted = True
                        break
                    alpha *= 0.5
                if not accepted:
                    converged = True  # no descent left along the Gauss-Newton direction
                    break
                X, U, J = X_try, U_try, J_try
                du = alpha * du
            else:
                U = U + du.reshape(N, m)
                X = X + self._state_change(cond, e0, du)
            if float(np.abs(du).max(initial=0.0)) < tolerance:
                converged = True
                break
            if opts.deadline is not None and (
                prep["time"] + time.perf_counter() - wall0 > opts.deadline
            ):
                break
            if iterations < budget:
                cond = self._subproblem(X, U, prep["ref_X"], prep["ref_U"], prep["numbers"])
        feedback_time = time.perf_counter() - wall0
        total = prep["time"] + feedback_time
        if status == STATUS_OK and opts.deadline is not None and total > opts.deadline:
            status = "deadline"
        if status == STATUS_OK and budget > 1 and not converged:
            status = "budget"
        if status == STATUS_OK and prep["reseeded"]:
            status = "reseeded"
        restart = False
        if status in ("qp_failed", "deadline"):
            X, U = prep["X"], fallback_U
            restart = status == "qp_failed"
        if not (np.isfinite(X).all() and np.isfinite(U).all()):
            X, U, restart = prep["X"], np.zeros_like(U), True
            status = "qp_failed"
        if self._clip_by_min_max:  # finite here (zeros otherwise)
            U = np.minimum(np.maximum(U, self.thrust_min), self.thrust_max)
        else:
            U = np.clip(U, self.thrust_min, self.thrust_max)
        thrust = U[0].copy()
        self._X, self._U, self._t = X, U, prep["t"]
        if restart:  # start the next step afresh, from the reference, with first_iterations
            self._X = None
        self.n_flagged += status != STATUS_OK
        self._u_prev = thrust
        return MpcStep(thrust, status, iterations, total, prep["time"], feedback_time,
                       X.copy(), U.copy())  # fmt: skip

    def control(
        self, t: float, x_hat: Any, current: Any = None, current_std: Any = None
    ) -> MpcStep:
        """Both phases at once: the thrust at time ``t`` (s) for the estimate ``x_hat`` (12,).

        ``current`` and ``current_std`` as for :meth:`prepare`.
        """
        self.prepare(t, current, current_std)
        return self.feedback(x_hat)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description of the controller."""
        return {
            "controller": "nmpc",
            "model": self.model.describe(),
            "options": self.options.describe(),
            "thrust_min": self.thrust_min.tolist(),
            "thrust_max": self.thrust_max.tolist(),
            "compiled": self._kernel.is_compiled,
            "held_heading": {
                "into_current": bool(getattr(self.reference, "into_current", False)),
                "current_threshold": self.reference.threshold,
                "accept_sigmas": HEADING_ACCEPT_SIGMAS,
                "release_sigmas": HEADING_RELEASE_SIGMAS,
            },
        }
