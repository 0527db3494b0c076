"""An LQR speed, depth and heading autopilot designed on the exact linear cruise model.

What is regulated, and why (see :mod:`uv_casadi.linearize`):

* x and y, the position along and across the track, are not states to
  regulate (nothing in the dynamics depends on them): they are dropped;
* of the rest, only the controllable subspace is kept: an orthonormal basis
  V of span[B, AB, ...] of the linear cruise model, on which the design
  model is ``(V^T A V, V^T B)``.  This leaves out the roll (phi, p), which
  the thrusters cannot reach and which the roll damping must settle on its
  own, and, without linear sway and heave damping, the combinations of v, w
  with the yaw and pitch angles that the Coriolis coupling leaves invariant;
* ``control.lqr`` on that subsystem gives K; the law is
  ``f = f_trim - K V^T (x - x_ref)``, clipped to the thruster limits, with
  the heading error wrapped to (-pi, pi].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import control
import numpy as np

from ..errors import InfeasibleRequestError, InputError
from ..model.vehicle import EULER_STATE_NAMES, VehicleModel
from ..simulation.results import Trajectory
from ..validation import check_instance, check_number, check_vector
from .linearisation import _krylov_basis, linearize
from .trim import TrimResult, trim_cruise

__all__ = ["DEFAULT_WEIGHTS", "Autopilot", "depth_heading_manoeuvre", "design_autopilot"]

DEFAULT_WEIGHTS: dict[str, float] = {
    "u": 0.1, "z": 0.25, "theta": 0.15, "psi": 0.1, "q": 0.5, "r": 0.5, "v": 1.0, "w": 1.0,
}  # fmt: skip
"""Bryson's rule: the acceptable excursion of each regulated state (m, m/s, rad, rad/s)."""

REGULATED = ("z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@dataclass
class Autopilot:
    """A state-feedback law ``thrust(t, state)`` for :func:`uv_casadi.simulate`.

    Attributes
    ----------
    trim : TrimResult
        The cruise it was designed at.
    gain : numpy.ndarray
        K (n_thrusters, k) on the coordinates ``V^T dx``.
    basis : numpy.ndarray
        V (10, k): the controllable subspace of the regulated states.
    regulated : tuple of str
        The states dx is taken over (all but x and y).
    thrust_min, thrust_max : numpy.ndarray
        Limits the law clips to (N).
    depth, heading : float
        The reference depth (m) and heading (rad); change them to command.
    speed : float
        Reference speed (m/s).
    """

    trim: TrimResult
    gain: np.ndarray
    basis: np.ndarray
    regulated: tuple[str, ...]
    thrust_min: np.ndarray
    thrust_max: np.ndarray
    depth: float = 0.0
    heading: float = 0.0
    speed: float = 0.0
    closed_loop_poles: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def reference(self) -> np.ndarray:
        """The 12-vector the law steers to: trim cruise at the commanded depth and heading."""
        ref = self.trim.state.copy()
        ref[2] = self.depth
        ref[5] = self.heading
        return ref

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        err = np.asarray(state, dtype=float)[:12] - self.reference()
        err[3:6] = np.angle(np.exp(1j * err[3:6]))  # wrapped angle errors
        idx = [EULER_STATE_NAMES.index(s) for s in self.regulated]
        f = self.trim.thrust - self.gain @ (self.basis.T @ err[idx])
        return np.clip(f, self.thrust_min, self.thrust_max)


def design_autopilot(
    model: VehicleModel,
    speed: float,
    *,
    weights: Mapping[str, float] | None = None,
    thrust_weight: float = 10.0,
    thrust_limits: tuple[float, float] = (-40.0, 40.0),
) -> Autopilot:
    """LQR speed, depth and heading autopilot at steady cruise ``speed``.

    Parameters
    ----------
    model : VehicleModel
        Usually the ``full`` model (the drag-free ones cruise with zero thrust).
    speed : float
        Cruise speed (m/s) > 0.
    weights : mapping, optional
        Acceptable excursion per state (Bryson's rule, Q = diag(1/e^2));
        defaults :data:`DEFAULT_WEIGHTS`.
    thrust_weight : float, optional
        Acceptable thrust excursion (N), R = I / thrust_weight^2.
    thrust_limits : (float, float), optional
        Clip bounds of the law (N), intersected with the model's own.

    Raises
    ------
    InputError
        On a bad argument, or a speed at which the vehicle cannot trim.
    InfeasibleRequestError
        When the LQR has no stabilising solution on the controllable subspace.
    """
    check_instance("model", model, VehicleModel, "from build_model()")
    speed = check_number("speed", speed, unit="m/s", positive=True)
    thrust_weight = check_number("thrust_weight", thrust_weight, unit="N", positive=True)
    limits = check_vector("thrust_limits", thrust_limits, 2, unit="N", finite=False)
    if not limits[0] < limits[1]:
        raise InputError("thrust_limits", f"must be (min, max) with min < max, got {thrust_limits}")
    trim = trim_cruise(model, speed)
    if not trim.success:
        raise InputError(
            "speed", f"= {speed:g} m/s: the vehicle cannot cruise there ({trim.message})"
        )
    sys = linearize(model, trim.state, trim.thrust)
    names = [str(s) for s in sys.state_labels]
    idx = [names.index(s) for s in REGULATED]
    a = np.asarray(sys.A)[np.ix_(idx, idx)]
    b = np.asarray(sys.B)[idx, :]
    basis = _krylov_basis(a, b)
    w = dict(DEFAULT_WEIGHTS if weights is None else weights)
    unknown = set(w) - set(REGULATED)
    if unknown:
        raise InputError(
            "weights", f"must name regulated states {REGULATED}, got {sorted(unknown)}"
        )
    q_full = np.diag([1 / w[s] ** 2 if s in w else 0.0 for s in REGULATED])
    a_c, b_c = basis.T @ a @ basis, basis.T @ b
    q_c = basis.T @ q_full @ basis
    q_c = 0.5 * (q_c + q_c.T) + 1e-9 * np.eye(basis.shape[1])  # exactly symmetric
    r = np.eye(b.shape[1]) / thrust_weight**2
    try:
        gain, _, poles = control.lqr(a_c, b_c, q_c, r)
    except (ValueError, np.linalg.LinAlgError) as exc:  # the Riccati solvers' failures
        raise InfeasibleRequestError(
            f"no stabilising LQR exists on the controllable subspace at {speed:g} m/s ({exc})"
        ) from exc
    lo_m, hi_m = model.params.thrust_bounds
    return Autopilot(
        trim=trim,
        gain=np.asarray(gain),
        basis=basis,
        regulated=REGULATED,
        thrust_min=np.maximum(lo_m, limits[0]),
        thrust_max=np.minimum(hi_m, limits[1]),
        depth=float(trim.state[2]),
        heading=float(trim.state[5]),
        speed=float(speed),
        closed_loop_poles=np.asarray(poles),
    )


def depth_heading_manoeuvre(
    model: VehicleModel,
    speed: float = 1.0,
    *,
    depth_change: float = 2.0,
    heading_change: float = math.radians(30.0),
    t_final: float = 40.0,
    dt: float = 0.01,
    compiled: bool | None = None,
    **design: object,
) -> tuple[Autopilot, Trajectory]:
    """Design the autopilot at ``speed`` and run a depth and heading change from cruise.

    Parameters
    ----------
    model : VehicleModel
        The vehicle flown (and linearised for the design).
    speed : float, optional
        Cruise speed (m/s) of the design and of the start.  Default 1.
    depth_change : float, optional
        Depth commanded below the start (m, down positive).  Default 2.
    heading_change : float, optional
        Heading commanded from the start's (rad).  Default 30 deg.
    t_final : float, optional
        Length of the run (s).  Default 40.
    dt : float, optional
        Step of the run (s).  Default 0.01.
    compiled : bool or None, optional
        The run's rollout in compiled C (``None``, the default: where a
        compiler works; :func:`~uv_casadi.simulate`).  ``False`` steps the
        model interpreted: the same trajectory to rounding, without the
        compilation (some seconds, once per model and process), which
        costs more than a run of a few thousand steps.
    **design
        Passed to :func:`design_autopilot` (``weights``, ``thrust_weight``,
        ``thrust_limits``).

    Returns
    -------
    (Autopilot, Trajectory)
        The autopilot and the closed-loop :class:`~uv_casadi.results.Trajectory`
        of the nonlinear model (thrusts within the limits by construction).

    Raises
    ------
    InputError
        ``compiled`` not True, False or None; the others as
        :func:`design_autopilot` and :func:`~uv_casadi.simulate`.
    """
    from ..simulation.runner import simulate

    if compiled is not None and not isinstance(compiled, bool):
        raise InputError("compiled", f"must be True, False or None, got {compiled!r}")
    pilot = design_autopilot(model, speed, **design)  # type: ignore[arg-type]
    start = pilot.trim.state.copy()
    pilot.depth = float(start[2] + depth_change)
    pilot.heading = float(start[5] + heading_change)
    traj = simulate(model, pilot, t_final=t_final, dt=dt, x0=start, compiled=compiled)
    return pilot, traj
