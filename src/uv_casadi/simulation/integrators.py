"""Fixed-step Runge-Kutta integrators built on the model's right-hand side.

Runge-Kutta methods are data (:class:`ButcherTableau`), stepped by one
generic routine (:func:`make_step`).  The classic fourth-order scheme of the
paper (eq. 22) is :data:`RK4`.  A :class:`Rollout` runs N steps in one call:
interpreted through CasADi's ``mapaccum``, or compiled to C (see
:mod:`uv_casadi.compiled`) where a compiler exists.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..caching import BoundedCache
from ..errors import CompilationError, CompilerWarning, InputError
from ..model.vehicle import VehicleModel
from ..validation import check_choice
from .results import wrap_angle

__all__ = [
    "EULER",
    "METHODS",
    "MIDPOINT",
    "RK4",
    "ROLLOUTS",
    "ButcherTableau",
    "Rollout",
    "RolloutResult",
    "explicit_step",
    "make_rollout",
    "make_step",
    "step_variants",
]


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge-Kutta method.

    Attributes
    ----------
    name : str
    a : tuple of tuples
        Strictly lower-triangular stage matrix, ``a[i][j]`` for j < i.
    b : tuple of float
        Weights.
    c : tuple of float
        Nodes (unused for autonomous systems; kept for completeness).
    order : int
        Classical order of accuracy.
    """

    name: str
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    c: tuple[float, ...]
    order: int

    def __hash__(self) -> int:
        # by name alone: equal tableaux share it, and a cache lookup need not hash every
        # coefficient (make_rollout looks one up per simulate())
        return hash(self.name)

    def __post_init__(self) -> None:
        s = len(self.b)
        if len(self.a) != s or len(self.c) != s:
            raise InputError(
                "ButcherTableau.a", f"(of {self.name!r}), b and c must have {s} stages each"
            )
        for i, row in enumerate(self.a):
            if len(row) != i:
                raise InputError(
                    f"ButcherTableau.a[{i}]",
                    f"(of {self.name!r}) must have {i} entries (an explicit method)",
                )


EULER = ButcherTableau("euler", a=((),), b=(1.0,), c=(0.0,), order=1)
MIDPOINT = ButcherTableau("midpoint", a=((), (0.5,)), b=(0.0, 1.0), c=(0.0, 0.5), order=2)
RK4 = ButcherTableau(
    "rk4",
    a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
    b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
    c=(0.0, 0.5, 0.5, 1.0),
    order=4,
)
"""The classic fourth-order Runge-Kutta scheme of eq. 22."""

METHODS: dict[str, ButcherTableau] = {t.name: t for t in (EULER, MIDPOINT, RK4)}


def explicit_step(rhs: Any, x: Any, dt: Any, tableau: ButcherTableau) -> Any:
    """One explicit Runge-Kutta step of ``dx/dt = rhs(x)`` on SX: ``x + dt sum_i b_i k_i``.

    The tableau's zero coefficients are skipped, so the expression is the one a step
    written out by hand would give (the integrator's, the plant's and the estimator's
    steps share it).
    """
    stages: list[Any] = []
    for row in tableau.a:
        xi = x
        for aij, kj in zip(row, stages, strict=True):
            if aij != 0.0:
                xi = xi + dt * aij * kj
        stages.append(rhs(xi))
    incr = ca.SX.zeros(x.numel())
    for bi, ki in zip(tableau.b, stages, strict=True):
        if bi != 0.0:
            incr = incr + bi * ki
    return x + dt * incr


def _tableau(method: str | ButcherTableau) -> ButcherTableau:
    if isinstance(method, ButcherTableau):
        return method
    return METHODS[check_choice("method", method, METHODS)]


def _build_step(
    name: str,
    rhs: ca.Function,
    extra: ca.SX | None,
    extra_name: str,
    project: ca.Function,
    to_euler: ca.Function,
    tab: ButcherTableau,
) -> ca.Function:
    """The step of tableau ``tab`` on ``rhs(state, thrust[, extra])``."""
    n_states, n_thr = rhs.size1_in(0), rhs.size1_in(1)
    x = ca.SX.sym("state", n_states)
    f = ca.SX.sym("thrust", n_thr)
    dt = ca.SX.sym("dt")
    args = [] if extra is None else [extra]
    x_next = project(explicit_step(lambda xi: rhs(xi, f, *args), x, dt, tab))
    # common-subexpression elimination: the stages share sines and cosines
    x_next, y_next = ca.cse([x_next, to_euler(x_next)])
    ins = [x, f, dt, *args]
    names = ["state", "thrust", "dt"] + ([] if extra is None else [extra_name])
    step = ca.Function(name, ins, [x_next, y_next], names, ["next_state", "euler_state"])
    if step.has_free():
        raise RuntimeError("internal error: step function has free symbols")
    return step


def make_step(
    model: VehicleModel, method: str | ButcherTableau = "rk4", *, parametric: bool = False
) -> ca.Function:
    """One integrator step as a named CasADi Function.

    ``{method}_step(state, thrust, dt) -> (next_state, euler_state)``: the
    thrust is held over the step (zero-order hold); ``next_state`` is
    projected onto the state manifold (unit quaternion) and ``euler_state``
    is its 12-vector [eta; nu].

    Parameters
    ----------
    model : VehicleModel
    method : str or ButcherTableau, optional
        ``"rk4"`` (default, eq. 22), ``"midpoint"`` or ``"euler"``.
    parametric : bool, optional
        ``True``: ``{method}_step(state, thrust, dt, p)``, the vehicle's
        numbers ``p`` an input (one Function for every vehicle of the
        model's structure).  Default ``False``: bound to ``model.p``.
    """
    tab = _tableau(method)
    par = model.parametric
    if parametric:
        p = ca.SX.sym("p", par.layout.size)
        on_numbers = numbers_step(model, tab)
        x = ca.SX.sym("state", model.n_states)
        f = ca.SX.sym("thrust", model.n_thrusters)
        dt = ca.SX.sym("dt")
        outs = on_numbers(x, f, dt, par.derive_numbers(p))
        return ca.Function(
            f"{tab.name}_step", [x, f, dt, p], list(outs),
            ["state", "thrust", "dt", "p"], ["next_state", "euler_state"],
        )  # fmt: skip
    return _build_step(
        f"{tab.name}_step", model.dynamics, None, "", model.project_state,
        model.to_euler_state, tab,
    )  # fmt: skip


_NUMBER_STEPS: BoundedCache[ca.Function] = BoundedCache(32)


def numbers_step(model: VehicleModel, method: str | ButcherTableau = "rk4") -> ca.Function:
    """``{method}_step_numbers(state, thrust, dt, numbers)``, shared by the model's structure.

    ``numbers`` is ``model.parametric.derive_numbers(p)``: what the right-hand
    side derives from the vehicle's numbers alone, computed once per run.
    """
    tab = _tableau(method)
    par = model.parametric

    def build() -> ca.Function:
        return _build_step(
            f"{tab.name}_step_numbers", par.dynamics_numbers, par.derived.symbol, "numbers",
            par.project_state, par.to_euler_state, tab,
        )  # fmt: skip

    return _NUMBER_STEPS.get((par.structure, tab), build)


HeldNumbers = tuple[tuple[str, tuple[int, ...] | None, float], ...]
"""Derived numbers a step variant holds as constants: (name, entries or None for all, value)."""

STILL_WATER: HeldNumbers = (("current", None, 0.0),)
"""No current: the current's nine multiply-adds per stage drop out."""

DEFAULT_ZEROS: HeldNumbers = (
    ("net_weight", None, 0.0),  # W = B
    ("arm", (0, 1), 0.0),  # W r_g - B r_b has no x or y: the CB on the CG's vertical
    ("damping_linear", (0, 1, 2, 4, 5), 0.0),  # linear damping in roll only
    ("m_a", (3,), 0.0),  # no roll added mass (a hull of revolution)
    ("gain", None, 1.0),  # thrusters deliver what is commanded
    ("offset", None, 0.0),
)
"""The exact zeros and ones of the paper's vehicle (and of most of its variations)."""

HELD_GROUPS: dict[str, HeldNumbers] = {"still water": STILL_WATER, "default zeros": DEFAULT_ZEROS}
"""The groups of numbers a step variant may hold, by name."""

STEP_VARIANTS: tuple[tuple[str, ...], ...] = (
    ("still water", "default zeros"),
    ("default zeros",),
    ("still water",),
)
"""The specialised steps of a compiled rollout, most specialised first (:func:`step_variants`)."""


def _held(
    model: VehicleModel, held: HeldNumbers, used: list[bool]
) -> tuple[tuple[int, float], ...]:
    """The (index, value) pairs of ``held`` in the numbers vector, where the step uses them."""
    d = model.parametric.derived
    out: list[tuple[int, float]] = []
    for name, entries, value in held:
        if name not in d.names:
            continue
        s = d.slice_of(name)
        size = s.stop - s.start
        picks = range(size) if entries is None else entries
        if entries is not None and max(entries) >= size:
            continue  # not stored densely in this structure: not held
        out.extend((s.start + i, value) for i in picks if used[s.start + i])
    return tuple(sorted(out))


_VARIANTS: BoundedCache[tuple[tuple[str, ca.Function, tuple[tuple[int, float], ...]], ...]] = (
    BoundedCache(32)
)


def step_variants(
    model: VehicleModel, method: str | ButcherTableau = "rk4"
) -> tuple[tuple[str, ca.Function, tuple[tuple[int, float], ...]], ...]:
    """Specialised forms of :func:`numbers_step` for the compiled rollout, by structure.

    Each of :data:`STEP_VARIANTS` holds some derived numbers as constants
    (zeros and ones): CasADi folds them away, as it does a model's own
    numbers, so a vehicle whose numbers have those values runs a step about
    as cheap as one with every number compiled in.  The rollout picks the
    variant from the numbers of each run (the first whose constants they
    have), so the choice is never the caller's and no vehicle is refused; the
    results are those of the general step, bit for bit (an ``x * 0`` or ``x +
    0`` folded away is exact), but for the sign of a zero.

    Returns
    -------
    tuple of (label, casadi.Function, fixed)
        Only variants that differ from the general step and from each other
        (a model without the ``current`` term has no still-water variant);
        ``fixed`` holds the (index, value) pairs of the numbers.
    """
    tab = _tableau(method)
    par = model.parametric

    def build() -> tuple[tuple[str, ca.Function, tuple[tuple[int, float], ...]], ...]:
        general = numbers_step(model, tab)
        numbers = par.derived.symbol
        x = ca.SX.sym("state", general.size1_in(0))
        f = ca.SX.sym("thrust", general.size1_in(1))
        dt = ca.SX.sym("dt")
        used = ca.which_depends(ca.vertcat(*general(x, f, dt, numbers)), numbers, 1, False)
        out: list[tuple[str, ca.Function, tuple[tuple[int, float], ...]]] = []
        seen: set[tuple[tuple[int, float], ...]] = set()
        for k, groups in enumerate(STEP_VARIANTS):
            parts = {g: _held(model, HELD_GROUPS[g], used) for g in groups}
            fixed = tuple(sorted(e for part in parts.values() for e in part))
            if not fixed or fixed in seen:
                continue
            label = ", ".join(g for g, part in parts.items() if part)
            seen.add(fixed)
            entries = [numbers[i] for i in range(numbers.numel())]
            for i, value in fixed:
                entries[i] = ca.SX(value)
            held_numbers = ca.vertcat(*entries)
            rhs = ca.Function(
                "dynamics_held", [x, f, numbers],
                [par.dynamics_numbers(x, f, held_numbers)], ["state", "thrust", "numbers"],
                ["state_dot"],
            )  # fmt: skip
            step = _build_step(
                f"{tab.name}_step_numbers_v{k}", rhs, numbers, "numbers", par.project_state,
                par.to_euler_state, tab,
            )  # fmt: skip
            out.append((label, step, fixed))
        return tuple(out)

    return _VARIANTS.get((par.structure, tab), build)


@dataclass
class RolloutResult:
    """What a rollout returns.

    Attributes
    ----------
    states : numpy.ndarray
        Model states on the grid, shape (n_done + 1, n_states).
    euler_states : numpy.ndarray
        The same as 12-vectors [eta; nu], shape (n_done + 1, 12).
    n_done : int
        Steps completed; equals the number asked unless the state went
        non-finite, in which case row ``n_done + 1`` was the first bad one and
        is not included.
    finished : bool
        All steps completed with finite states.
    extent : float or None
        With ``run(..., watch=i)``: the largest ``|states[:, i]|`` (the Euler
        runner's check of the pitch), else None.
    """

    states: np.ndarray
    euler_states: np.ndarray
    n_done: int
    finished: bool
    extent: float | None = None


def _compile_disabled() -> bool:
    return os.environ.get("UV_CASADI_NO_COMPILE", "").strip() not in ("", "0")


_KERNELS: BoundedCache[Any] = BoundedCache(32)
_MAPS: BoundedCache[ca.Function] = BoundedCache(64)


class Rollout:
    """N integrator steps in one call, interpreted or compiled.

    Parameters
    ----------
    model : VehicleModel
    method : str or ButcherTableau, optional
        Default ``"rk4"``.
    compiled : bool or None, optional
        ``True``: compile to C (warn and fall back to the interpreted
        rollout when no compiler works); ``False``: interpreted CasADi
        ``mapaccum``; ``None`` (default): compile unless the environment
        variable ``UV_CASADI_NO_COMPILE`` is set.

    Notes
    -----
    The step takes the vehicle's derived numbers as an input
    (:func:`numbers_step`), so one compiled library, and one interpreted
    ``mapaccum`` per number of steps N, serves every vehicle of the model's
    structure: :meth:`run` takes another vehicle's ``p``.  The compiled
    library is cached on disk by the hash of its source (see
    :mod:`uv_casadi.simulation.compiled`), so a second process pays no
    compilation, and in the process by structure.  It also holds the
    :func:`step_variants` of the structure: a vehicle in still water, or with
    the paper's exact zeros and ones, runs a step with those folded away,
    with the same results.
    """

    def __init__(
        self,
        model: VehicleModel,
        method: str | ButcherTableau = "rk4",
        compiled: bool | None = None,
    ) -> None:
        self.model = model
        self.tableau = _tableau(method)
        self.step = numbers_step(model, self.tableau)
        self._current_at = model.parametric.derived.slice_of("current").start
        self._bound_step: ca.Function | None = None
        self._bound_maps: dict[int, ca.Function] = {}
        self._kernel: Any = None
        want = (not _compile_disabled()) if compiled is None else bool(compiled)
        if want:
            from .compiled import cache_dir, compile_rollout

            key = (model.structure, self.tableau, str(cache_dir()))
            try:
                self._kernel = _KERNELS.get(
                    key,
                    lambda: compile_rollout(
                        self.step,
                        model.to_euler_state,
                        self._current_at,
                        step_variants(model, self.tableau),
                        batch=True,  # simulate_batch runs its cases side by side
                    ),
                )
            except CompilationError as exc:
                warnings.warn(
                    f"no C compiler could build the integrator ({exc}); "
                    "using the interpreted CasADi rollout",
                    CompilerWarning,
                    stacklevel=2,
                )

    @property
    def is_compiled(self) -> bool:
        """Whether the compiled C rollout is in use."""
        return self._kernel is not None

    @property
    def kernel(self) -> Any:
        """The loaded :class:`~uv_casadi.simulation.compiled.CompiledRollout`, or None."""
        return self._kernel

    def _mapaccum(self, n: int, own_numbers: bool) -> ca.Function:
        if own_numbers:  # the model's own numbers folded in: fewer operations to interpret
            return self._bound_mapaccum(n)
        step = self.step

        def build() -> ca.Function:
            acc = step.mapaccum(f"{step.name()}_x{n}", n)
            x0 = ca.MX.sym("state0", step.size1_in(0))
            thrust = ca.MX.sym("thrust", step.size1_in(1), n)
            dt = ca.MX.sym("dt")
            numbers = ca.MX.sym("numbers", step.size1_in(3), n)
            xs, ys = acc(x0, thrust, ca.repmat(dt, 1, n), numbers)
            return ca.Function(
                f"rollout_{n}",
                [x0, thrust, dt, numbers],
                [xs, ys],
                ["state0", "thrust", "dt", "numbers"],
                ["states", "euler_states"],
            )

        return _MAPS.get((self.model.structure, self.tableau, n), build)

    def _bound_mapaccum(self, n: int) -> ca.Function:
        """The mapaccum of the step bound to the model's numbers (the interpreter's fast case)."""
        maps = self._bound_maps
        fn = maps.get(n)
        if fn is None:
            if self._bound_step is None:
                self._bound_step = make_step(self.model, self.tableau)
            step = self._bound_step
            acc = step.mapaccum(f"{step.name()}_x{n}", n)
            x0 = ca.MX.sym("state0", step.size1_in(0))
            thrust = ca.MX.sym("thrust", step.size1_in(1), n)
            dt = ca.MX.sym("dt")
            xs, ys = acc(x0, thrust, ca.repmat(dt, 1, n))
            fn = ca.Function(
                f"rollout_{n}", [x0, thrust, dt], [xs, ys], ["state0", "thrust", "dt"],
                ["states", "euler_states"],
            )  # fmt: skip
            if len(maps) < 8:
                maps[n] = fn
        return fn

    def numbers(self, p: Any = None) -> np.ndarray:
        """The derived numbers of ``p`` (default: the model's own vehicle)."""
        if p is None:
            return self.model.numbers
        arr = self.model.parametric.check(p)
        return np.asarray(self.model.parametric.derive_numbers(arr), dtype=float).reshape(-1)

    def run(
        self,
        state0: np.ndarray,
        thrust: np.ndarray,
        dt: float,
        p: Any = None,
        current: np.ndarray | None = None,
        *,
        wrap_angles: bool = False,
        watch: int | None = None,
    ) -> RolloutResult:
        """Integrate from ``state0`` under a thrust profile.

        Parameters
        ----------
        state0 : array, shape (n_states,)
            Initial model state (not the 12-vector unless the model is Euler).
        thrust : array, shape (N, n_thrusters)
            Thrust (N) held over each of the N steps.
        dt : float
            Step (s).
        p : array, optional
            Another vehicle's parameter vector (same structure); default the
            model's own ``model.p``.
        current : array, shape (N, 3), optional
            A current (NED, m/s) held over each step, in place of the
            constant one of ``p`` (the ``current`` term must be on to feel it).
        wrap_angles : bool, optional
            ``euler_states`` with its angles wrapped to (-pi, pi], as
            :func:`~uv_casadi.simulation.results.wrap_angle` does (to the bit).
            Default ``False``: the model's own angles (Euler kinematics
            integrate them unwrapped).
        watch : int, optional
            A state index: the result's ``extent`` is the largest
            ``|states[:, watch]|``, found by the C loop as it runs.
        """
        return self._run(
            state0, thrust, dt, self.numbers(p), current, own=p is None, wrap=wrap_angles,
            watch=watch,
        )  # fmt: skip

    def run_numbers(
        self, state0: np.ndarray, thrust: np.ndarray, dt: float, numbers: np.ndarray
    ) -> RolloutResult:
        """:meth:`run` on derived numbers already computed (``parametric.derive_numbers(p)``).

        The batch runner derives every case's numbers in one call; nothing is
        checked here (the caller checked ``p``).
        """
        return self._run(state0, thrust, dt, np.asarray(numbers, dtype=float), None, own=False)

    def _run(
        self,
        state0: np.ndarray,
        thrust: np.ndarray,
        dt: float,
        numbers: np.ndarray,
        current: np.ndarray | None,
        own: bool,
        wrap: bool = False,
        watch: int | None = None,
    ) -> RolloutResult:
        x0 = np.ascontiguousarray(state0, dtype=float).reshape(-1)
        f = np.ascontiguousarray(thrust, dtype=float)
        n = f.shape[0]
        extent: float | None = None
        if self._kernel is not None:
            box = None if watch is None else np.zeros(1)
            states, outs, n_done = self._kernel(
                x0, f, float(dt), numbers, current, wrap_angles=wrap, watch=watch, extent_out=box
            )
            extent = None if box is None else float(box[0])
        else:
            states = np.empty((n + 1, self.model.n_states))
            outs = np.empty((n + 1, 12))
            states[0] = x0
            outs[0] = self.model.euler_state(x0)
            if n > 0 and own and current is None:
                xs, ys = self._mapaccum(n, True)(x0, f.T, float(dt))
            elif n > 0:
                per_step = np.tile(numbers[:, None], (1, n))
                if current is not None:
                    at = self._current_at
                    per_step[at : at + 3, :] = np.asarray(current, dtype=float).T
                xs, ys = self._mapaccum(n, False)(x0, f.T, float(dt), per_step)
            if n > 0:
                states[1:] = np.asarray(xs).T
                outs[1:] = np.asarray(ys).T
            bad = ~np.all(np.isfinite(states), axis=1)
            n_done = int(np.argmax(bad)) - 1 if bad.any() else n
            if wrap:
                outs[:, 3:6] = wrap_angle(outs[:, 3:6])
            if watch is not None:
                extent = float(np.max(np.abs(states[: n_done + 1, watch])))
        finished = n_done == n
        return RolloutResult(
            states=states[: n_done + 1],
            euler_states=outs[: n_done + 1],
            n_done=n_done,
            finished=finished,
            extent=extent,
        )


ROLLOUTS: BoundedCache[Rollout] = BoundedCache(16)
"""The rollouts :func:`make_rollout` built, by (model, method, compiled): at most 16."""


def make_rollout(
    model: VehicleModel, method: str | ButcherTableau = "rk4", compiled: bool | None = None
) -> Rollout:
    """The model's :class:`Rollout`, kept in the bounded cache :data:`ROLLOUTS`.

    ``Rollout(model, method, compiled)`` builds one that the caller holds.
    """
    tab = _tableau(method)
    want = (not _compile_disabled()) if compiled is None else bool(compiled)
    return ROLLOUTS.get((id(model), tab, want), lambda: Rollout(model, tab, compiled=want))
