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

__all__ = [
    "EULER",
    "METHODS",
    "MIDPOINT",
    "RK4",
    "ROLLOUTS",
    "ButcherTableau",
    "Rollout",
    "RolloutResult",
    "make_rollout",
    "make_step",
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


def _tableau(method: str | ButcherTableau) -> ButcherTableau:
    if isinstance(method, ButcherTableau):
        return method
    return METHODS[check_choice("method", method, METHODS)]


def make_step(model: VehicleModel, method: str | ButcherTableau = "rk4") -> ca.Function:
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
    """
    tab = _tableau(method)
    x = ca.SX.sym("state", model.n_states)
    f = ca.SX.sym("thrust", model.n_thrusters)
    dt = ca.SX.sym("dt")
    stages: list[ca.SX] = []
    for row in tab.a:
        xi = x
        for aij, kj in zip(row, stages, strict=True):
            if aij != 0.0:
                xi = xi + dt * aij * kj
        stages.append(model.dynamics(xi, f))
    incr = ca.SX.zeros(model.n_states)
    for bi, ki in zip(tab.b, stages, strict=True):
        if bi != 0.0:
            incr = incr + bi * ki
    x_next = model.project_state(x + dt * incr)
    # common-subexpression elimination: the stages share sines and cosines
    x_next, y_next = ca.cse([x_next, model.to_euler_state(x_next)])
    step = ca.Function(
        f"{tab.name}_step",
        [x, f, dt],
        [x_next, y_next],
        ["state", "thrust", "dt"],
        ["next_state", "euler_state"],
    )
    if step.has_free():
        raise RuntimeError("internal error: step function has free symbols")
    return step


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
    """

    states: np.ndarray
    euler_states: np.ndarray
    n_done: int
    finished: bool


def _compile_disabled() -> bool:
    return os.environ.get("UV_CASADI_NO_COMPILE", "").strip() not in ("", "0")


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
    The interpreted rollout builds one ``mapaccum`` Function per number of
    steps N (cached).  The compiled rollout is one C function for any N and
    dt, compiled once per model and cached on disk by the hash of its source
    (see :mod:`uv_casadi.compiled`), so a second process pays no compilation.
    """

    def __init__(
        self,
        model: VehicleModel,
        method: str | ButcherTableau = "rk4",
        compiled: bool | None = None,
    ) -> None:
        self.model = model
        self.tableau = _tableau(method)
        self.step = make_step(model, self.tableau)
        self._maps: dict[int, ca.Function] = {}
        self._kernel: Any = None
        want = (not _compile_disabled()) if compiled is None else bool(compiled)
        if want:
            from .compiled import compile_rollout

            try:
                self._kernel = compile_rollout(self.step, model.to_euler_state)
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

    def _mapaccum(self, n: int) -> ca.Function:
        fn = self._maps.get(n)
        if fn is None:
            acc = self.step.mapaccum(f"{self.step.name()}_x{n}", n)
            x0 = ca.MX.sym("state0", self.model.n_states)
            thrust = ca.MX.sym("thrust", self.model.n_thrusters, n)
            dt = ca.MX.sym("dt")
            xs, ys = acc(x0, thrust, ca.repmat(dt, 1, n))
            fn = ca.Function(
                f"rollout_{n}",
                [x0, thrust, dt],
                [xs, ys],
                ["state0", "thrust", "dt"],
                ["states", "euler_states"],
            )
            self._maps[n] = fn
        return fn

    def run(self, state0: np.ndarray, thrust: np.ndarray, dt: float) -> RolloutResult:
        """Integrate from ``state0`` under a thrust profile.

        Parameters
        ----------
        state0 : array, shape (n_states,)
            Initial model state (not the 12-vector unless the model is Euler).
        thrust : array, shape (N, n_thrusters)
            Thrust (N) held over each of the N steps.
        dt : float
            Step (s).
        """
        x0 = np.ascontiguousarray(state0, dtype=float).reshape(-1)
        f = np.ascontiguousarray(thrust, dtype=float)
        n = f.shape[0]
        if self._kernel is not None:
            states, outs, n_done = self._kernel(x0, f, float(dt))
        else:
            states = np.empty((n + 1, self.model.n_states))
            outs = np.empty((n + 1, 12))
            states[0] = x0
            outs[0] = self.model.euler_state(x0)
            if n > 0:
                xs, ys = self._mapaccum(n)(x0, f.T, float(dt))
                states[1:] = np.asarray(xs).T
                outs[1:] = np.asarray(ys).T
            bad = ~np.all(np.isfinite(states), axis=1)
            n_done = int(np.argmax(bad)) - 1 if bad.any() else n
        finished = n_done == n
        return RolloutResult(
            states=states[: n_done + 1],
            euler_states=outs[: n_done + 1],
            n_done=n_done,
            finished=finished,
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
