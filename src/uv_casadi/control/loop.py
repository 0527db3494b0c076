"""Plant, sensors, estimator and controller together: :func:`closed_loop`, :class:`ControlResult`.

One control period at a time (:func:`uv_casadi.closedloop.run_closed_loop`
does the plant, sensor and estimator side): at ``t_k`` the controller sees
the estimator's state and current, never the plant's; its thrust is held
over the period; the plant (its own numbers, gains, lag, current) moves;
the sensors sample it; the estimator updates.  Per step the controller's
solve time, iterations and status are kept: a flagged step is counted and
reported, never silent.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ..closedloop.estimator import (
    DEFAULT_CURRENT_NOISE,
    DEFAULT_PROCESS_NOISE,
    ExtendedKalmanFilter,
)
from ..closedloop.plant import Plant
from ..closedloop.result import ClosedLoopResult
from ..closedloop.run import run_closed_loop
from ..closedloop.sensors import SensorSuite
from ..errors import InputError
from ..model.kinematics import rotation_matrices
from ..model.vehicle import VehicleModel
from ..simulation.results import wrap_angle
from ..validation import check_instance, check_state, check_vector
from .mpc import MpcStep
from .reference import DEFAULT_CURRENT_THRESHOLD, LEARNT_CURRENT_THRESHOLD, Reference

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "KNOWN_START_STD",
    "LEARNT_CURRENT_NOISE",
    "LEARNT_MODEL_ERROR",
    "MISMATCH_MODEL_ERROR",
    "MISMATCH_MODEL_ERROR_TIME",
    "MISMATCH_PROCESS_NOISE",
    "ControlResult",
    "Controller",
    "attitude_error",
    "closed_loop",
    "current_threshold_for",
    "default_estimator",
    "mismatch_params",
]

KNOWN_START_STD: tuple[float, ...] = (0.05,) * 3 + (0.02,) * 3 + (0.02,) * 6 + (0.2, 0.2)
"""Prior standard deviations of :func:`closed_loop`'s default estimator: the run starts
from a known state (a surveyed launch point, at rest), [x, y, z] (m), [phi, theta, psi]
(rad), [u, v, w, p, q, r] (m/s, rad/s) and the horizontal current (m/s)."""

MISMATCH_PROCESS_NOISE: tuple[float, ...] = tuple(
    10 * v for v in (0.005, 0.005, 0.005, 0.002, 0.002, 0.002)
)
"""A constant process noise for a model 20 % off: ten times the plant's calm-sea
disturbance.  :func:`closed_loop`'s default estimator (the plain filter then) was built
with it until the
filter's ``model_error`` (:data:`MISMATCH_MODEL_ERROR`) replaced it: a constant noise
must be as large at rest as in the fastest manoeuvre, and in a manoeuvre the current
still absorbs the model's error."""

MISMATCH_MODEL_ERROR: tuple[float, float] = (0.2, 0.2)
"""``model_error`` of :func:`default_estimator`'s plain filter (``learn=False``, and any
that does not learn the whole vehicle; :func:`closed_loop`'s default until 2026-12-25):
its model's accelerations without thrust and its thrust's are taken to be 20 % off, the
spread of :func:`~uv_casadi.control.draw_plant`'s plants, on top of the calm-sea process
noise."""

MISMATCH_MODEL_ERROR_TIME = 3.0
"""``model_error_time`` (s) of :func:`default_estimator`'s filters: how long its
model's error stays the same (a few seconds of a manoeuvre)."""

LEARNT_MODEL_ERROR: tuple[float, float] = (0.05, 0.2)
"""``model_error`` of :func:`default_estimator` for a filter that learns the vehicle (the
thrust lag and every number :func:`mismatch_params` names): the numbers of its forces
without thrust are in its states, so what is left of their error is the learnt numbers'
own, taken as 5 % where :data:`MISMATCH_MODEL_ERROR` takes 20 %; its thrust's stays 20 %
(the delivered thrust is learnt through a lag it learns as it goes: at 5 % the filter of
notebook 07, default sensors in a 0.21 m/s current, grew sure of the wrong numbers in the
transit and ended with its current 21 mm/s off, against 1 mm/s at 20 %; a throw-away run).
With :data:`LEARNT_CURRENT_NOISE` it sets the current's spread at rest (about ``sqrt(q a /
k)`` for a random walk ``q`` seen through an acceleration noise ``a`` on a damping rate
``k``); see there."""

LEARNT_CURRENT_NOISE = 0.0005
"""``current_noise`` (m/s/sqrt(s)) of :func:`default_estimator` for a filter that learns
the vehicle: 0.01 m/s in 400 s, a quarter of
:data:`~uv_casadi.closedloop.DEFAULT_CURRENT_NOISE`.  A filter that does not learn the
vehicle explains its model's error by its current, an error that changes with the
manoeuvre, so its current must be free to move quickly; one that learns it keeps the
current for the water alone, which changes slowly, and may average it for longer.

Tuned as the others (0.002 and 20 % of both parts), the learning filter's current kept a
spread of 11-14 mm/s at rest on the Monte Carlo's plant 16 while its error was 1 mm/s, so its
0.013 m/s current lay 1.2 standard deviations from still water and the hull was held
sideways to it (0.12 m off).  This noise alone brings the spread to 5.5-9 mm/s, the model
error alone to 11-13; the two together to 3 mm/s, and the hull faces the water
(``tests/unit/control/test_closed_loop.py``, ``docs/mpc.md``)."""


def mismatch_params(model: VehicleModel | None = None) -> dict[str, float]:
    """``estimate_params`` for a plant unlike its model as :func:`~uv_casadi.control.draw_plant`'s.

    The numbers its plants differ by, each with the prior standard deviation
    of its factor: the drag (axial, cross-flow and linear, each its own
    factor), the added mass, the body lift and the centre of buoyancy's
    height (``hydrostatics.r_b[2]``, the CG at the origin), 0.2 each (drawn
    within +-20 %); and each thruster's gain, 0.05 (+-5 %).  Pass it to
    :func:`default_estimator` (or to
    :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`) to have the filter
    estimate them with the state.

    Parameters
    ----------
    model : VehicleModel, optional
        The controller's model: one gain per thruster of it, and the numbers
        that are 0 in it left out (no factor moves them: a vehicle without
        body lift, a CB at the CG).  Default: the paper's four thrusters, all
        ten numbers.

    Returns
    -------
    dict
        ``{parameter name: prior sd of its factor}``.
    """
    if model is not None:
        check_instance("model", model, VehicleModel, "build one with build_model")
    n = 4 if model is None else model.n_thrusters
    out = {name: 0.2 for name in (
        "hydrodynamics.cd_axial", "hydrodynamics.cd_crossflow", "hydrodynamics.damping_linear",
        "hydrodynamics.added_mass", "hydrodynamics.cl_body", "hydrostatics.r_b[2]",
    )}  # fmt: skip
    out.update({f"thrusters.gain[{i}]": 0.05 for i in range(n)})
    if model is not None:
        layout = model.parametric.layout
        p = np.asarray(model.p, dtype=float)
        out = {name: sd for name, sd in out.items() if np.any(p[layout.indices([name])] != 0.0)}
    return out


def current_threshold_for(estimator: ExtendedKalmanFilter | None) -> float:
    """The held heading's threshold (m/s) for the estimator a controller is run with.

    :data:`~uv_casadi.control.LEARNT_CURRENT_THRESHOLD` for a filter that learns the thrust
    lag and every number :func:`mismatch_params` names for its model (its spread of the
    current then covers the model's errors), as :func:`default_estimator`'s does by
    default; :data:`~uv_casadi.control.DEFAULT_CURRENT_THRESHOLD` otherwise, and for
    ``None`` (no estimator known: the threshold that holds for any).
    """
    if estimator is None:
        return DEFAULT_CURRENT_THRESHOLD
    check_instance("estimator", estimator, ExtendedKalmanFilter)
    learns = _learns_the_vehicle(
        estimator.model, estimator.estimate_thrust_lag, estimator.estimate_params
    )
    return LEARNT_CURRENT_THRESHOLD if learns else DEFAULT_CURRENT_THRESHOLD


def _learns_the_vehicle(
    model: VehicleModel, estimate_thrust_lag: Any, estimate_params: Any
) -> bool:
    """Whether a filter learns the thrust lag and every number :func:`mismatch_params`
    names for ``model``: what :func:`current_threshold_for` and :func:`default_estimator`'s
    tuning ask of "an estimator that learns the vehicle"."""
    lag = isinstance(estimate_thrust_lag, (bool, np.bool_)) and bool(estimate_thrust_lag)
    if not lag or not isinstance(estimate_params, Mapping):
        return False  # anything else is not learning (the filter names a bad one at start)
    return bool(estimate_params) and set(mismatch_params(model)) <= set(estimate_params)


class Controller(Protocol):
    """What :func:`closed_loop` drives: a :class:`~uv_casadi.control.NonlinearMPC` or a
    :class:`~uv_casadi.control.TrackingLQR`."""

    reference: Reference
    thrust_min: np.ndarray
    thrust_max: np.ndarray

    def reset(self, thrust0: Any = None) -> Any:
        """Start a new run."""

    def control(
        self, t: float, x_hat: Any, current: Any = None, current_std: Any = None
    ) -> MpcStep:
        """The thrust at time ``t`` for the estimate ``x_hat`` and the estimated current."""

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""


def attitude_error(angles: Any, target: Any) -> np.ndarray:
    """Geodesic angle (rad) between attitudes: the rotation taking one to the other.

    Parameters
    ----------
    angles : array (n, 3) or (3,)
        [phi, theta, psi] (rad).
    target : array (n, 3) or (3,)
        The attitudes to compare with (rad).

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``arccos((trace(R_a^T R_b) - 1) / 2)`` in [0, pi].
    """
    Ra = rotation_matrices(np.asarray(angles, dtype=float))
    Rb = rotation_matrices(np.asarray(target, dtype=float))
    tr = np.einsum("nij,nij->n", Ra, np.broadcast_to(Rb, Ra.shape))
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


@dataclass
class ControlResult(ClosedLoopResult):
    """A run under a controller: a :class:`~uv_casadi.closedloop.ClosedLoopResult` and more.

    Attributes
    ----------
    solve_time : numpy.ndarray, shape (n,)
        The controller's wall time per step (s).
    feedback_time : numpy.ndarray, shape (n,)
        Of which the feedback phase (s): state in, thrust out.
    iterations : numpy.ndarray of int, shape (n,)
    status : tuple of str
        Per step: ``"ok"`` or why it was flagged.
    held_pose : numpy.ndarray, shape (n + 1, 6)
        The pose the controller aimed to hold at each time (its reference
        past the plan, the heading into its estimated current).
    reference : Reference or None
        The reference as run: a ``current_threshold`` of ``None`` filled in
        with the estimator's (:func:`current_threshold_for`).
    controller : dict
        The controller's description.
    """

    solve_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    feedback_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iterations: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    status: tuple[str, ...] = ()
    held_pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    reference: Reference | None = None
    controller: dict[str, Any] = field(default_factory=dict)

    @property
    def n_flagged(self) -> int:
        """Steps whose solve failed or ran out of its budget (the previous plan was applied)."""
        return sum(s != "ok" for s in self.status)

    def position_error(self, target: Any = None) -> np.ndarray:
        """Distance (m) of the true position from ``target`` (3,) or the held pose, (n + 1,)."""
        goal = self.held_pose[:, :3] if target is None else np.asarray(target, dtype=float)[:3]
        return np.linalg.norm(self.truth[:, :3] - goal, axis=1)

    def attitude_error(self, target: Any = None) -> np.ndarray:
        """Geodesic attitude error (rad) from ``target`` [phi, theta, psi] or the held pose."""
        goal = self.held_pose[:, 3:6] if target is None else np.asarray(target, dtype=float)[3:6]
        return attitude_error(self.truth[:, 3:6], goal)

    def hold_error(self, t_from: float, target: Any = None) -> tuple[float, float]:
        """Largest position (m) and attitude (rad) errors from ``t_from`` (s) to the end."""
        sel = self._window(t_from)
        return (float(self.position_error(target)[sel].max()),
                float(self.attitude_error(target)[sel].max()))  # fmt: skip

    def hold_error_parts(self, t_from: float, target: Any = None) -> dict[str, float]:
        """The hold's errors from ``t_from`` (s) to the end, axis by axis: where a miss comes from.

        A finless hull pushes only along its axis, so a hold's error splits
        into what the thrusters act on (along the hull, depth, pitch, yaw) and
        what they cannot (across the hull, corrected only by turning and
        moving, or by the current's push); a hold that oscillates shows as a
        large speed.

        Parameters
        ----------
        t_from : float
            Start of the window (s), as for :meth:`hold_error`.
        target : 6 floats, optional
            [x, y, z, phi, theta, psi] (m, rad) to compare with, e.g.
            :func:`~uv_casadi.control.allowed_pose`; default: the pose the
            controller held at each step (:attr:`held_pose`).

        Returns
        -------
        dict
            The largest magnitude over the window of: ``along`` and ``across``
            (m), the horizontal position error in the frame of the compared
            pose's heading (``along`` on its nose's direction, ``across`` to
            starboard); ``depth`` (m, down positive); ``roll``, ``pitch``,
            ``yaw`` (rad), the Euler angles' differences wrapped (``wrap_angle``)
            (near level, to first order the components of the rotation whose
            angle is :meth:`hold_error`'s geodesic); ``speed`` (m/s), the
            hull's speed over ground.

        Raises
        ------
        InputError
            On a ``t_from`` past the run's end, or a ``target`` not of 6 finite numbers.
        """
        sel = self._window(t_from)
        if target is None:
            goal = self.held_pose[sel, :6]
        else:
            what = "[x, y, z, phi, theta, psi]"
            pose = check_vector("target", target, 6, unit="m, rad", what=what)
            goal = np.broadcast_to(pose, (int(sel.sum()), 6))
        eta = self.truth[sel, :6]
        e = eta[:, :3] - goal[:, :3]
        c, s = np.cos(goal[:, 5]), np.sin(goal[:, 5])
        angles = wrap_angle(eta[:, 3:6] - goal[:, 3:6])
        parts = {
            "along": c * e[:, 0] + s * e[:, 1],
            "across": -s * e[:, 0] + c * e[:, 1],
            "depth": e[:, 2],
            "roll": angles[:, 0],
            "pitch": angles[:, 1],
            "yaw": angles[:, 2],
            "speed": np.linalg.norm(self.truth[sel, 6:9], axis=1),
        }
        return {name: float(np.abs(v).max()) for name, v in parts.items()}

    def _window(self, t_from: float) -> np.ndarray:
        """The rows from ``t_from`` (s) to the end; an InputError naming it past the end."""
        sel = self.t >= t_from - 1e-9
        if not np.any(sel):
            raise InputError("t_from", f"must be at most the run's end {self.t[-1]:g} s")
        return sel

    def solve_time_stats(self) -> dict[str, float]:
        """Median, 99th percentile and largest solve time per step (s)."""
        st = self.solve_time
        return {
            "median": float(np.median(st)),
            "p99": float(np.percentile(st, 99)),
            "max": float(st.max()),
            "feedback_median": float(np.median(self.feedback_time)),
        }

    def columns(self) -> tuple[list[str], np.ndarray]:
        """The CLI's CSV columns and rows (one per control time).

        True state and commanded thrust first (the columns of every CSV of
        the package), then the estimate (``est_*``), the actual thrust
        (``actual_f*``), the held pose (``held_*``) and per step the solve
        time (s), iterations and status (0 ok, 1 flagged); the last row
        repeats the last thrust and has no step.
        """
        from ..simulation.results import STATE_NAMES, thrust_names

        n = self.thrust.shape[0]
        names = ["t", *STATE_NAMES, *thrust_names(self.thrust.shape[1])]
        thrust = np.vstack([self.thrust, self.thrust[-1:]])
        parts = [self.t[:, None], self.truth, thrust]
        names += [f"est_{s}" for s in self.state_names]
        parts.append(self.estimate)
        if self.actual_thrust is not None:
            names += [f"actual_f{i + 1}" for i in range(self.actual_thrust.shape[1])]
            parts.append(np.vstack([self.actual_thrust, self.actual_thrust[-1:]]))
        names += ["held_x", "held_y", "held_z", "held_phi", "held_theta", "held_psi"]
        parts.append(self.held_pose)
        per_step = np.full((n + 1, 4), np.nan)
        per_step[:n, 0] = self.solve_time
        per_step[:n, 1] = self.feedback_time
        per_step[:n, 2] = self.iterations
        per_step[:n, 3] = [s != "ok" for s in self.status]
        names += ["solve_time", "feedback_time", "iterations", "flagged"]
        parts.append(per_step)
        return names, np.hstack(parts)

    def plot_control(
        self, path: str | os.PathLike[str] | None = None, *, plan: Any = None,
        period: float | None = None,
    ) -> Figure:  # fmt: skip
        """:func:`uv_casadi.control.figures.plot_control` of this run."""
        from .figures import plot_control

        return plot_control(self, path, plan=plan, period=period)


def closed_loop(
    controller: Controller,
    plant: Plant,
    *,
    sensors: SensorSuite | str | os.PathLike[str] | None = "default",
    estimator: ExtendedKalmanFilter | None = None,
    t_final: float = 40.0,
    period: float = 0.1,
    x0: Any = None,
    seed: int | None = None,
    progress: Any = None,
) -> ControlResult:
    """Run a controller on a plant through its sensors and an estimator.

    Parameters
    ----------
    controller : NonlinearMPC or TrackingLQR
        Built on the controller's model (not the plant's numbers).
    plant : Plant
        The true vehicle (:class:`~uv_casadi.closedloop.Plant`,
        :func:`~uv_casadi.control.draw_plant`).
    sensors : SensorSuite, "default", "perfect", path or None, optional
        The sensors on board; default ``"default"``.
    estimator : ExtendedKalmanFilter, optional
        Default :func:`default_estimator` of the controller's model, which
        learns the vehicle for a controller that takes its numbers (a
        :class:`~uv_casadi.control.NonlinearMPC`, or any with ``set_params``
        and ``params``) and is the plain filter (``learn=False``) for one that
        does not (a :class:`~uv_casadi.control.TrackingLQR` keeps its own
        numbers and no current, and would gain nothing but the cost).  One that
        estimates the vehicle's numbers (``estimate_params``) hands them to such
        a controller at every step
        (:meth:`~uv_casadi.control.NonlinearMPC.set_params`; its numbers are put
        back after the run).  A controller that weighs the sway by how well the
        position is known (:meth:`~uv_casadi.control.NonlinearMPC.set_position_covariance`)
        gets the estimate's horizontal position covariance at every step, and its
        own back after the run.
        A reference without a ``current_threshold`` of its own (``None``, the
        default of :meth:`~uv_casadi.control.Reference.hold` and
        :meth:`~uv_casadi.control.Reference.track`) takes this estimator's,
        :func:`current_threshold_for`, for the run.
    t_final : float, optional
        Length of the run (s); default 40.
    period : float, optional
        Control period (s); default 0.1.
    x0 : array (12,), optional
        The plant's true initial state; default at rest at the origin.
    seed : int, optional
        Seeds the plant, the sensors (and every random draw of the run).
    progress : callable, optional
        Called as ``progress(k, n)`` after each control step.

    Returns
    -------
    ControlResult

    Notes
    -----
    The controller is changed for the run (the reference's threshold filled
    in, the learnt numbers set at every step) and put back after it, also
    when the run raises: run one closed loop at a time on a controller (two
    threads, or a closed loop inside another's ``progress``, would share its
    state).
    """
    check_instance("plant", plant, Plant)
    if not hasattr(controller, "control") or not hasattr(controller, "reference"):
        raise InputError(
            "controller", f"must be a NonlinearMPC or a TrackingLQR, got {controller!r}"
        )
    model = getattr(controller, "model", None)
    # a controller that takes the vehicle's numbers (an NMPC, or one that forwards them)
    takes_numbers = callable(getattr(controller, "set_params", None))
    if estimator is None:
        if model is None:
            raise InputError("estimator", "must be given for a controller without a model")
        # learning the vehicle buys a controller that cannot take its numbers nothing
        estimator = default_estimator(model, x0, learn=takes_numbers)
    reference_before = controller.reference
    steps: list[MpcStep] = []
    held: list[np.ndarray] = []
    ekf = estimator
    n_total = round(t_final / period) if period > 0 else 0

    # an NMPC takes the numbers an estimator of them estimates, for this run only
    adapts = takes_numbers and ekf.estimate_params is not None
    params_before: np.ndarray | None = None
    # one that weighs the sway by how well the position is known takes the estimate's spread
    takes_spread = callable(getattr(controller, "set_position_covariance", None))
    spread_before = getattr(controller, "position_covariance", None) if takes_spread else None
    if adapts:
        adaptive: Any = controller  # set_params and params, as a NonlinearMPC's
        params_before = np.array(adaptive.params, dtype=float)

    def law(t: float, _estimate: np.ndarray) -> np.ndarray:
        std = ekf.std_[12 : 12 + ekf.n_current]
        if adapts:
            p = ekf.params_estimate_
            assert p is not None
            controller.set_params(p)  # type: ignore[attr-defined]
        if takes_spread:  # (an estimator that diverged keeps the last finite spread)
            spread = ekf.covariance_[:2, :2]
            if np.isfinite(spread).all():
                controller.set_position_covariance(spread)  # type: ignore[attr-defined]
        step = controller.control(t, ekf.estimate, ekf.current_estimate, std)
        steps.append(step)
        held.append(_held(controller, ekf))
        if progress is not None:
            progress(len(steps), n_total)
        return step.thrust

    reference_used = reference_before
    try:
        # a reference without a threshold of its own takes the estimator's, for this run only
        if isinstance(reference_before, Reference) and reference_before.current_threshold is None:
            reference_used = replace(
                reference_before, current_threshold=current_threshold_for(estimator)
            )
            controller.reference = reference_used
        controller.reset()
        base = run_closed_loop(plant, sensors, ekf, law, t_final, period=period, x0=x0,
                               seed=seed)  # fmt: skip
        held.append(_held(controller, ekf))
        meta = dict(base.meta)
        meta["controller"] = controller.describe()
    finally:
        if adapts:  # the controller's numbers as they were before the run
            assert params_before is not None
            controller.set_params(params_before)  # type: ignore[attr-defined]
        if takes_spread:  # the spread it had before the run
            controller.set_position_covariance(spread_before)  # type: ignore[attr-defined]
        if controller.reference is reference_used:  # not one set during the run
            controller.reference = reference_before
    return ControlResult(
        t=base.t, truth=base.truth, current=base.current, estimate=base.estimate,
        covariance=base.covariance, thrust=base.thrust, state_names=base.state_names,
        actual_thrust=base.actual_thrust, counts=base.counts, meta=meta,
        solve_time=np.array([s.solve_time for s in steps]),
        feedback_time=np.array([s.feedback_time for s in steps]),
        iterations=np.array([s.iterations for s in steps], dtype=int),
        status=tuple(s.status for s in steps), held_pose=np.array(held),
        reference=reference_used, controller=meta["controller"],
    )  # fmt: skip


def default_estimator(
    model: VehicleModel,
    x0: Any = None,
    *,
    learn: bool = True,
    thrust_time_constant: float | None = None,
    estimate_thrust_lag: bool | np.bool_ | None = None,
    estimate_params: dict[str, float] | None = None,
    model_error: tuple[float, float] | None = None,
    current_noise: float | None = None,
    compiled: bool | None = None,
) -> ExtendedKalmanFilter:
    """:func:`closed_loop`'s estimator: an EKF on the controller's model that learns the vehicle.

    Started at the known initial state (:data:`KNOWN_START_STD`), with the
    sensors' own noises, the calm-sea process noise
    (:data:`~uv_casadi.closedloop.DEFAULT_PROCESS_NOISE`) and on top of it the
    model's error (:data:`MISMATCH_MODEL_ERROR_TIME`): loose where the model's
    forces are large, trusted at rest, where the current is all that is left
    to tell.

    By default (``learn=True``) it learns the vehicle as it goes: the
    thrusters' time constant (``estimate_thrust_lag``) and every number
    :func:`mismatch_params` names (``estimate_params``: drag, added mass, body
    lift, CB height, thruster gains, as factors on the model's), which
    :func:`closed_loop` hands to a :class:`~uv_casadi.control.NonlinearMPC` at
    every step.  Its model's errors are then in its states: it is tuned with
    what is left of them (:data:`LEARNT_MODEL_ERROR`: 5 % of the forces
    without thrust, the thrust's 20 %) and a current that moves slowly
    (:data:`LEARNT_CURRENT_NOISE`), so its spread of the current at rest is
    what it knows, and its held heading's threshold is
    :data:`~uv_casadi.control.LEARNT_CURRENT_THRESHOLD`
    (:func:`current_threshold_for`).  ``learn=False`` gives the plain filter
    (the default until 2026-12-25): the model's numbers, the thrust at once,
    :data:`MISMATCH_MODEL_ERROR` (20 % of both parts) and
    :data:`~uv_casadi.closedloop.DEFAULT_CURRENT_NOISE`; in the Monte Carlo's
    currents 66 and 78 of 100 runs succeed with it, 91 and 90 with the
    learning one (perfect and default sensors; docs/mpc.md).

    Parameters
    ----------
    model : VehicleModel
        The controller's model (with the ``current`` term).
    x0 : array (12,), optional
        The known initial state; default at rest at the origin.
    learn : bool, optional
        Learn the vehicle (default ``True``): ``estimate_thrust_lag`` and
        ``estimate_params`` default to ``True`` and ``mismatch_params(model)``;
        ``False``: to ``False`` and ``None`` (the plain filter).
    thrust_time_constant : float or None, optional
        The thrusters' time constant (s) if known, as
        :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`; default ``None``
        (the thrust at once, as the controller's model takes it); with
        ``estimate_thrust_lag`` the prior's median.
    estimate_thrust_lag : bool or None, optional
        Estimate the thrusters' time constant online, as
        :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`; default ``None``:
        ``learn``.
    estimate_params : dict or None, optional
        Numbers of the vehicle to estimate online as factors on the model's, as
        :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`; default ``None``:
        :func:`mismatch_params` (those a drawn plant differs by) where ``learn``,
        none otherwise.
    model_error : (float, float) or None, optional
        Relative errors of the model's accelerations without thrust and of its
        thrust's, as :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`;
        ``None`` (default): :data:`LEARNT_MODEL_ERROR` for a filter that learns
        the vehicle, :data:`MISMATCH_MODEL_ERROR` otherwise (``(0, 0)`` gives
        the constant process noise alone, which the filter's own ``None`` means).
    current_noise : float or None, optional
        Random walk of each current component (m/s/sqrt(s)), as
        :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`; default
        :data:`LEARNT_CURRENT_NOISE` for a filter that learns the vehicle,
        :data:`~uv_casadi.closedloop.DEFAULT_CURRENT_NOISE` otherwise.
    compiled : bool or None, optional
        As :class:`~uv_casadi.closedloop.ExtendedKalmanFilter`.

    Returns
    -------
    ExtendedKalmanFilter
        Not yet started (:func:`closed_loop` starts it with the sensors).
    """
    check_instance("model", model, VehicleModel, "build one with build_model")
    start = np.zeros(12) if x0 is None else check_state("x0", x0)
    if not isinstance(learn, (bool, np.bool_)):
        raise InputError("learn", f"must be True or False, got {learn!r}")
    if estimate_thrust_lag is None:
        estimate_thrust_lag = bool(learn)
    elif isinstance(estimate_thrust_lag, (bool, np.bool_)):
        estimate_thrust_lag = bool(estimate_thrust_lag)
    else:
        raise InputError(
            "estimate_thrust_lag", f"must be True, False or None, got {estimate_thrust_lag!r}"
        )
    if estimate_params is None and learn:
        estimate_params = mismatch_params(model)
    learns = _learns_the_vehicle(model, estimate_thrust_lag, estimate_params)
    if model_error is None:
        model_error = LEARNT_MODEL_ERROR if learns else MISMATCH_MODEL_ERROR
    if current_noise is None:
        current_noise = LEARNT_CURRENT_NOISE if learns else DEFAULT_CURRENT_NOISE
    return ExtendedKalmanFilter(
        model, estimate0=start, initial_std=KNOWN_START_STD,
        process_noise=DEFAULT_PROCESS_NOISE, model_error=model_error,
        model_error_time=MISMATCH_MODEL_ERROR_TIME, thrust_time_constant=thrust_time_constant,
        estimate_thrust_lag=estimate_thrust_lag, estimate_params=estimate_params,
        current_noise=current_noise, compiled=compiled,
    )  # fmt: skip


def _held(controller: Controller, ekf: ExtendedKalmanFilter) -> np.ndarray:
    current = getattr(controller, "heading_current", None)
    if current is None:  # a controller without a held-heading rule: the reference's own
        return controller.reference.held_pose(ekf.current_estimate)
    return controller.reference.held_pose(current, threshold=0.0)  # the controller decided
