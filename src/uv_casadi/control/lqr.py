"""The cheap baseline: a time-varying LQR along the reference, :class:`TrackingLQR`.

The exact linearisation of the controller's model (the RK4 map over one
control period, ``x_{k+1} ~ A_k x_k + B_k u_k`` about the reference) along
the whole reference, then the discrete Riccati recursion backward from a
``tail`` past the plan's end::

    K_k = (R + B_k' P_{k+1} B_k)^{-1} B_k' P_{k+1} A_k
    P_k = Q + A_k' P_{k+1} (A_k - B_k K_k)

and the law ``u = u_ref(t) - K_k (x_hat - x_ref(t))``, clipped to the
thrust bounds.  Gains and references are computed once (no optimisation
at run time: microseconds per step), with the same weights as the NMPC
(:data:`~uv_casadi.control.mpc.DEFAULT_WEIGHTS`) but its ``across`` one (the
sway's, which the NMPC turns with the held heading and scales by the position's
spread; the baseline keeps the diagonal).  It knows nothing of the
current, of obstacles, of bounds beyond clipping, or of the manoeuvres a
nonholonomic hull needs to correct a sideways error: what NMPC buys.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import InputError
from ..model.vehicle import VehicleModel
from ..validation import check_instance, check_number
from .mpc import MpcOptions, MpcStep, _kernel_for
from .reference import Reference, unwrap_near

__all__ = ["TrackingLQR"]


class TrackingLQR:
    """Time-varying LQR along a :class:`~uv_casadi.control.Reference` (see the module docstring).

    Parameters
    ----------
    model : VehicleModel
        The controller's model.
    reference : Reference
    period : float, optional
        The control period (s) the gains are computed for; default 0.1.
    tail : float, optional
        How long past the plan's end the Riccati recursion starts (s); the
        gain held after the end is the one at the end.  Default 60.
    options : MpcOptions, optional
        Weights, thrust bounds and terminal factor (the rest is unused);
        default :class:`~uv_casadi.control.MpcOptions()`.
    """

    def __init__(
        self,
        model: VehicleModel,
        reference: Reference,
        *,
        period: float = 0.1,
        tail: float = 60.0,
        options: MpcOptions | None = None,
    ) -> None:
        check_instance("model", model, VehicleModel, "build one with build_model")
        check_instance("reference", reference, Reference)
        self.period = check_number("period", period, unit="s", positive=True)
        self.tail = check_number("tail", tail, unit="s", positive=True)
        opts = MpcOptions() if options is None else options
        check_instance("options", opts, MpcOptions)
        self.model = model
        self.reference = reference
        self.options = opts
        m = model.n_thrusters
        if reference.thrusts.shape[1] != m:
            raise InputError(
                "reference", f"has {reference.thrusts.shape[1]} thrusters, the model {m}"
            )
        lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), (m,)) for v in
                  (opts.thrust_min, opts.thrust_max))  # fmt: skip
        vlo, vhi = (np.asarray(b, dtype=float) for b in model.params.thrust_bounds)
        self.thrust_min = np.maximum(lo, vlo)
        self.thrust_max = np.minimum(hi, vhi)
        euler = model.with_kinematics("euler")
        kernel = _kernel_for(euler, opts.substeps, opts.compiled)
        n = int(np.ceil((reference.end_time + self.tail) / self.period))
        grid = self.period * np.arange(n + 1)
        X, U = reference.sample(grid)
        X[:, 5] = np.unwrap(X[:, 5])
        numbers = np.array(euler.numbers, dtype=float)
        numbers[euler.parametric.derived.slice_of("current")] = 0.0
        _, A, B = kernel(X[:-1], U, self.period, numbers)
        q = np.concatenate([opts.weight("position", 3), opts.weight("attitude", 3),
                            opts.weight("velocity", 3), opts.weight("rate", 3)])  # fmt: skip
        Q = np.diag(q)
        R = float(opts.weight("thrust", 1)[0]) * np.eye(m)
        P = opts.terminal_factor * Q
        K = np.empty((n, m, 12))
        for k in range(n - 1, -1, -1):
            BtP = B[k].T @ P
            K[k] = np.linalg.solve(R + BtP @ B[k], BtP @ A[k])
            P = Q + A[k].T @ P @ (A[k] - B[k] @ K[k])
            P = 0.5 * (P + P.T)
        self._grid, self._X, self._U, self._K = grid, X, U, K
        self._hold_index = min(round(reference.end_time / self.period), n - 1)

    def reset(self, thrust0: Any = None) -> TrackingLQR:
        """Nothing to forget (the gains are fixed); returns ``self``."""
        return self

    @property
    def heading_current(self) -> np.ndarray:
        """The current the held heading faces: none (zeros), since the gains are fixed on the
        plan's end pose; :func:`~uv_casadi.control.closed_loop` records that pose as held."""
        return np.zeros(3)

    def control(
        self, t: float, x_hat: Any, current: Any = None, current_std: Any = None
    ) -> MpcStep:
        """``u_ref(t) - K(t) (x_hat - x_ref(t))``, clipped; ``current`` and its std unused."""
        wall0 = time.perf_counter()
        k = min(int(np.floor(t / self.period + 1e-9)), self._hold_index if t >=
                self.reference.end_time else len(self._K) - 1)  # fmt: skip
        k = max(k, 0)
        x = np.array(x_hat, dtype=float).reshape(-1)[:12]
        ref = self._X[k]
        x[3:6] = unwrap_near(x[3:6], ref[3:6])
        u_ref = self._U[k] if k < len(self._U) else np.zeros(self.thrust_min.size)
        u = np.clip(u_ref - self._K[k] @ (x - ref), self.thrust_min, self.thrust_max)
        wall = time.perf_counter() - wall0
        return MpcStep(u, "ok", 0, wall, 0.0, wall, self._X[k : k + 1].copy(), u[None, :].copy())

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "controller": "lqr", "model": self.model.describe(), "period": self.period,
            "tail": self.tail, "thrust_min": self.thrust_min.tolist(),
            "thrust_max": self.thrust_max.tolist(),
        }  # fmt: skip
