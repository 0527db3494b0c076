"""An extended Kalman filter of the 12 states and the current, on the symbolic model.

State
    ``s = [x, y, z, phi, theta, psi, u, v, w, p, q, r, c_N, c_E]`` (and
    ``c_D`` with ``vertical_current=True``): the 12-vector of the
    controller's model in Euler angles (its Euler twin, 12 states: the
    filter stays far from the pitch singularity at +-90 deg, where eq. 6
    breaks down; a vehicle that loops must use another attitude error
    state), and the current in NED (m/s), a random walk.  The current enters
    the model through ``nu_r = nu - [R^T v_c; 0]``: it is read from the
    filter's state, never from the plant.

Prediction
    An RK4 step of the model's right-hand side ``dynamics(state, thrust, p)``
    with the current slots of ``p`` replaced by the state's current (held over
    the step), and its exact Jacobian ``F = d s_next / d s`` by
    :func:`casadi.jacobian` of the step: one named CasADi Function
    ``ekf_predict(state, thrust, dt, numbers) -> (next_state, F)``, compiled
    to C where a compiler works.  The covariance follows
    ``P <- F P F^T + Q_d`` with the trapezoidal ``Q_d = (F Q_c F^T + Q_c)
    dt / 2`` of the continuous white noise ``Q_c = diag(0 (pose), a^2
    (nu, the process noise), q_c^2 (current))``.  Intervals longer than
    ``max_step`` are cut into equal steps.  With ``model_error = (e_h, e_t)``
    the process noise grows with what the model is unsure of: ``a_i^2 +
    (e_h |a_h,i| + e_t |a_t,i|)^2 T`` in each degree of freedom, where
    ``a_h`` is the model's acceleration without thrust (restoring, damping,
    lift, Coriolis, the current's drag) and ``a_t`` the thrust's, at the
    estimate (``ekf_model_error``), and ``T`` (``model_error_time``) the
    time over which such an error stays the same.  A model whose numbers are
    20 % off is 20 % off in its forces, not by a constant: trusted at rest,
    loose in a fast manoeuvre, where a constant noise would let the
    current absorb the manoeuvre's model error.

Update
    Each sensor at its own rate: the samples taken at one time are stacked
    and processed together; a sensor without a sample is simply not there.
    ``y - h(x)`` with angle residuals wrapped to (-pi, pi], ``H`` the exact
    Jacobian of ``h`` (:class:`~uv_casadi.closedloop.sensors.MeasurementModel`),
    ``R`` the sensor's declared variances (a perfect sensor is trusted to
    :data:`NOISE_FLOOR`).  A sample whose normalised innovation squared
    exceeds the ``gate`` quantile of the chi-square law is rejected (an
    outlier), and counted.  The covariance update is Joseph's form
    ``(I - K H) P (I - K H)^T + K R K^T``, symmetrised, so it stays
    symmetric positive definite.

Start
    From a prior (``estimate0``, ``current0``, ``initial_std``; broad by
    default) updated by the first samples (an iterated update, since lever
    arms make ``h`` nonlinear in the attitude).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np
from scipy.special import chdtri

from ..caching import BoundedCache
from ..errors import InputError
from ..model.vector import STRUCTURAL_PARAMS
from ..model.vehicle import EULER_STATE_NAMES, VehicleModel
from ..simulation.integrators import RK4, ButcherTableau, explicit_step
from ..validation import check_instance, check_integer, check_number, check_state, check_vector
from .kernel import FunctionKernel
from .plant import DEFAULT_DISTURBANCE
from .sensors import Measurement, SensorSuite, _wrap, _wrap_at

__all__ = [
    "CURRENT_STATE_NAMES",
    "DEFAULT_CURRENT_NOISE",
    "DEFAULT_INITIAL_STD",
    "DEFAULT_PROCESS_NOISE",
    "DEFAULT_THRUST_LAG_PRIOR",
    "NOISE_FLOOR",
    "UNESTIMABLE_PARAMS",
    "ExtendedKalmanFilter",
    "make_lag_prediction",
    "make_model_error",
    "make_param_prediction",
    "make_prediction",
]

DEFAULT_PROCESS_NOISE: tuple[float, ...] = DEFAULT_DISTURBANCE
"""White accelerations the filter allows for, [surge, sway, heave] (m/s/sqrt(s)) and
[roll, pitch, yaw] (rad/s/sqrt(s)): the plant's default disturbance."""

DEFAULT_CURRENT_NOISE = 0.002
"""Random-walk intensity of each estimated current component (m/s/sqrt(s)): 0.04 m/s
in 400 s.  0 would freeze the estimate once converged."""

DEFAULT_INITIAL_STD: tuple[float, ...] = (
    100.0, 100.0, 100.0, 1.0, 1.0, math.pi, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 0.5,
)  # fmt: skip
"""Prior standard deviations of [x, y, z, phi, theta, psi, u, v, w, p, q, r] and of each
current component (m, rad, m/s, rad/s, m/s): broad, so the first samples decide."""

NOISE_FLOOR = 1e-6
"""The smallest standard deviation the filter assigns to an output (SI units): a
perfect sensor is trusted to this, so the update stays well defined."""

CURRENT_STATE_NAMES: tuple[str, ...] = ("current_north", "current_east", "current_down")

DEFAULT_THRUST_LAG_PRIOR = 0.05
"""Prior median (s) of the thrusters' time constant a filter estimating it starts from (when
no ``thrust_time_constant`` is given): small thrusters spin up in tens of milliseconds."""

LAG_ESTIMATE_STEP = 0.05
"""Longest prediction step (s) of a filter estimating the thrusters' lag."""

_PREDICTIONS: BoundedCache[ca.Function] = BoundedCache(8)
_KERNELS: BoundedCache[FunctionKernel] = BoundedCache(8)
_ERRORS: BoundedCache[ca.Function] = BoundedCache(8)
_ERROR_KERNELS: BoundedCache[FunctionKernel] = BoundedCache(8)


def _numbers_with_current(euler: VehicleModel, numbers: Any, current: Any) -> Any:
    """The derived ``numbers`` with their first ``current.numel()`` current slots replaced."""
    at = euler.parametric.derived.slice_of("current").start
    nc = current.numel()
    parts = [numbers[:at], current]
    if nc < 3:
        parts.append(numbers[at + nc : at + 3])
    parts.append(numbers[at + 3 :])
    return ca.vertcat(*parts)


def _prediction_function(
    name: str, s: Any, thrust: Any, dt: Any, last: tuple[str, Any], s_next: Any
) -> ca.Function:
    """``name(state, thrust, dt, <last>) -> (next_state, F)`` of a step ``s_next`` of ``s``,
    with its exact Jacobian ``F``, dense; ``last`` is the fourth input's (name, symbol)."""
    jac = ca.densify(ca.jacobian(s_next, s))
    s_next, jac = ca.cse([s_next, jac])
    fn = ca.Function(
        name, [s, thrust, dt, last[1]], [s_next, jac],
        ["state", "thrust", "dt", last[0]], ["next_state", "F"],
    )  # fmt: skip
    if fn.has_free():
        raise RuntimeError(f"internal error: {name} has free symbols")
    return fn


def make_prediction(
    model: VehicleModel, n_current: int = 2, tableau: ButcherTableau = RK4
) -> ca.Function:
    """The filter's prediction Function of a model (its Euler twin) with the current as states.

    ``ekf_predict(state, thrust, dt, numbers) -> (next_state, F)``: ``state``
    is ``[12-vector; current (n_current)]``, ``numbers`` the model's derived
    numbers (``parametric.derive_numbers(p)``), whose current slots are
    replaced by the state's current (the first ``n_current`` of north, east,
    down; the others stay the numbers'); ``F`` is the exact Jacobian of the
    step, dense (n, n).
    """
    euler = model.with_kinematics("euler")
    par = euler.parametric
    n = 12 + n_current
    s = ca.SX.sym("state", n)
    f = ca.SX.sym("thrust", euler.n_thrusters)
    dt = ca.SX.sym("dt")
    numbers = par.derived.symbol
    with_current = _numbers_with_current(euler, numbers, s[12:n])

    def rhs(state: Any) -> Any:
        return ca.vertcat(par.dynamics_numbers(state[:12], f, with_current), ca.SX.zeros(n_current))

    # the current is held over the step (its rows of the stages are zero), so
    # substituting s[12:] in the numbers for each stage is exact
    s_next = explicit_step(rhs, s, dt, tableau)
    return _prediction_function("ekf_predict", s, f, dt, ("numbers", numbers), s_next)


def _augmented_prediction(
    model: VehicleModel, n_current: int, lag: bool, groups: Sequence[Sequence[int]]
) -> ca.Function:
    """The prediction of :func:`make_lag_prediction` (``lag``, no ``groups``: on the derived
    numbers) and of :func:`make_param_prediction` (on ``p``, its ``groups`` scaled by factors)."""
    euler = model.with_kinematics("euler")
    par = euler.parametric
    nt = euler.n_thrusters
    m = 12 + n_current
    at = m + (nt + 1 if lag else 0)  # the first factor
    s = ca.SX.sym("state", at + len(groups))
    f = ca.SX.sym("thrust", nt)
    dt = ca.SX.sym("dt")
    if groups:  # the numbers derived from p, scaled by the factors, inside the step
        last = ("p", ca.SX.sym("p", par.layout.size))
        scale = [ca.SX(1.0)] * par.layout.size
        for j, group in enumerate(groups):
            for i in group:
                scale[i] = s[at + j]
        numbers = par.derive_numbers(last[1] * ca.vertcat(*scale))
    else:
        last = ("numbers", par.derived.symbol)
        numbers = last[1]
    with_current = _numbers_with_current(euler, numbers, s[12:m])
    thrust, held = f, s[m:]
    if lag:  # the delivered thrust's exact mean over the step, and its end
        thrust, end = _lagged_thrust(f, s[m : m + nt], s[m + nt], dt)
        held = ca.vertcat(end, s[m + nt :])

    def rhs(x: Any) -> Any:
        return par.dynamics_numbers(x, thrust, with_current)

    x_next = explicit_step(rhs, s[:12], dt, RK4)
    name = "ekf_predict" + ("_lag" if lag else "") + ("_params" if groups else "")
    return _prediction_function(name, s, f, dt, last, ca.vertcat(x_next, s[12:m], held))


def _lagged_thrust(u: Any, actual: Any, log_tau: Any, dt: Any) -> tuple[Any, Any]:
    """The first-order lag's delivered thrust over a step of ``dt`` with ``u`` held: its exact
    mean ``u + (f - u) T / dt (1 - exp(-dt / T))`` and its end ``u + (f - u) exp(-dt / T)``."""
    tau = ca.exp(log_tau)
    decay = ca.exp(-dt / tau)
    return u + (actual - u) * (tau / dt * (1 - decay)), u + (actual - u) * decay


def make_lag_prediction(model: VehicleModel, n_current: int = 2) -> ca.Function:
    """The filter's prediction with the thrusters' lag estimated: two more blocks of states.

    ``ekf_predict_lag(state, thrust, dt, numbers) -> (next_state, F)``: ``state``
    is ``[12-vector; current (n_current); f_actual (n_thrusters); log T]``, the
    thrust the thrusters deliver (N) and the log of their first-order time
    constant (s).  Over the step the commanded ``thrust`` u is held and the
    delivered one follows ``df/dt = (u - f) / T`` exactly: the model's RK4
    step takes its mean over the step, ``u + (f - u) T / dt (1 - exp(-dt / T))``,
    and the step ends at ``u + (f - u) exp(-dt / T)``; ``T`` and the current are
    held.  ``F`` is the exact Jacobian, dense.
    """
    return _augmented_prediction(model, n_current, True, ())


def make_param_prediction(
    model: VehicleModel, groups: Sequence[Sequence[int]], n_current: int = 2, lag: bool = False
) -> ca.Function:
    """The filter's prediction with some of the vehicle's numbers estimated as factors.

    ``ekf_predict_params(state, thrust, dt, p) -> (next_state, F)``: ``state``
    is ``[12-vector; current (n_current); k (len(groups))]``, where factor
    ``k_j`` multiplies the entries ``groups[j]`` of the parameter vector ``p``
    (:func:`~uv_casadi.model.vector.parameter_layout`; 1: the model's own
    value).  The step derives the model's numbers (``derive_numbers``) from
    ``p`` so scaled, replaces their current by the state's, and takes the RK4
    step of :func:`make_prediction`; the factors and the current are held.
    With ``lag`` (``ekf_predict_lag_params``) the delivered thrusts and log T
    of :func:`make_lag_prediction` sit between the current and the factors,
    and the step takes the lagged thrust as it does.  ``F`` is the exact
    Jacobian, dense, through the derivation: how a 20 % larger added mass or a
    higher centre of buoyancy would have moved the step.
    """
    size = model.parametric.layout.size
    flat = [int(i) for group in groups for i in group]
    if (
        not groups or not all(groups) or len(set(flat)) != len(flat)
        or not all(0 <= i < size for i in flat)
    ):  # fmt: skip
        raise InputError(
            "groups",
            f"must be non-empty groups of distinct indices of p (0..{size - 1}), none in two "
            f"groups; got {groups!r}",
        )
    return _augmented_prediction(model, n_current, lag, groups)


UNESTIMABLE_PARAMS: tuple[str, ...] = ("environment.current", *STRUCTURAL_PARAMS)
"""Parameter keys a filter cannot take as factors: the current is a state of its own, and the
keys of the model's structure (:data:`~uv_casadi.model.vector.STRUCTURAL_PARAMS`: the lag,
``estimate_thrust_lag``'s, the saturation, the thrust directions, the centre of gravity) are
what its compiled Functions, and a controller's, were built for."""


def _param_groups(
    model: VehicleModel, spec: Any
) -> tuple[tuple[str, ...], tuple[tuple[int, ...], ...], np.ndarray]:
    """``estimate_params`` checked: its names, their entries of ``p`` and the factors' prior sds."""
    if not isinstance(spec, Mapping) or not spec:
        raise InputError(
            "estimate_params",
            "must be a non-empty dict of parameter names (a key of parameter_layout(), e.g. "
            "'hydrodynamics.added_mass', or one entry, e.g. 'hydrostatics.r_b[2]') to the "
            f"prior standard deviation of their factor, e.g. 0.2; got {spec!r}",
        )
    layout = model.parametric.layout
    p = np.asarray(model.p, dtype=float)
    names: list[str] = []
    groups: list[tuple[int, ...]] = []
    stds: list[float] = []
    for name, std in spec.items():
        if not isinstance(name, str):
            raise InputError("estimate_params", f"keys must be parameter names, got {name!r}")
        if name.split("[", 1)[0] in UNESTIMABLE_PARAMS:
            raise InputError(
                "estimate_params",
                f"cannot take {name!r} as a factor: none of {', '.join(UNESTIMABLE_PARAMS)} "
                "can be (the current has a state of its own, the lag estimate_thrust_lag; "
                "the others are the model's structure)",
            )
        try:
            idx = tuple(layout.indices([name]))
        except InputError as exc:  # an unknown key or entry: named as the dict's
            raise InputError(
                "estimate_params", f"has {name!r}, not a parameter: its {exc.argument} {exc.detail}"
            ) from None
        for other, group in zip(names, groups, strict=True):
            if set(group).intersection(idx):
                raise InputError(
                    "estimate_params", f"has {name!r} and {other!r}, which share entries of p"
                )
        if not np.any(p[list(idx)] != 0.0):
            raise InputError(
                "estimate_params",
                f"{name!r} is 0 in the model, so no factor can move it; got {spec!r}",
            )
        sd = check_number(f"estimate_params[{name!r}]", std, positive=True)
        names.append(name)
        groups.append(idx)
        stds.append(float(sd))
    return tuple(names), tuple(groups), np.array(stds)


def make_model_error(model: VehicleModel, n_current: int = 2) -> ca.Function:
    """The accelerations whose relative error the filter's process noise covers.

    ``ekf_model_error(state, thrust, numbers) -> (hydro, thrust_part)``: of
    the model's (Euler twin's) body accelerations ``d nu / dt`` (6,) (m/s^2,
    rad/s^2, eq. 8), the part without thrust (``hydro``: restoring, damping,
    lift, Coriolis and the current's drag) and the thrust's own part; the
    state and the numbers as for :func:`make_prediction`.
    """
    euler = model.with_kinematics("euler")
    par = euler.parametric
    n = 12 + n_current
    s = ca.SX.sym("state", n)
    f = ca.SX.sym("thrust", euler.n_thrusters)
    numbers = par.derived.symbol
    with_current = _numbers_with_current(euler, numbers, s[12:n])
    free = par.dynamics_numbers(s[:12], ca.SX.zeros(euler.n_thrusters), with_current)[6:12]
    full = par.dynamics_numbers(s[:12], f, with_current)[6:12]
    return ca.Function(
        "ekf_model_error", [s, f, numbers], [ca.densify(free), ca.densify(full - free)],
        ["state", "thrust", "numbers"], ["hydro", "thrust_part"],
    )  # fmt: skip


try:  # numpy.linalg.solve's own kernels, without its per-call checks and error state
    from numpy.linalg import _umath_linalg

    _SOLVERS: Any = (_umath_linalg.solve1, _umath_linalg.solve)
except (ImportError, AttributeError):  # pragma: no cover - another numpy's layout
    _SOLVERS = None


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` of a square float ``a`` and a 1-D or 2-D float ``b``.

    The same LAPACK call (the gufunc numpy.linalg.solve calls, ``signature="dd->d"``)
    without its wrapper's costs; where the result is not finite (a singular ``a``)
    ``numpy.linalg.solve`` makes it again, and raises its ``LinAlgError``.
    """
    if _SOLVERS is not None:
        out: np.ndarray = _SOLVERS[b.ndim - 1](a, b, signature="dd->d")
        if np.isfinite(out).all():
            return out
    return np.linalg.solve(a, b)


class ExtendedKalmanFilter:
    """EKF of the 12 states and the current (see the module docstring).

    Parameters
    ----------
    model : VehicleModel
        The controller's model: its terms must include ``current``; no
        thruster lag.  The filter runs on its Euler twin with its numbers
        (``model.p``), never the plant's.
    sensors : SensorSuite or None, optional
        The sensors the filter believes it has (rates do not matter, noises
        and lever arms do); default the suite the samples come from (given
        to :meth:`start`).
    process_noise : 6 floats, optional
        White accelerations allowed for (m/s/sqrt(s), rad/s/sqrt(s)); default
        :data:`DEFAULT_PROCESS_NOISE`.
    current_noise : float, optional
        Random walk of each current component (m/s/sqrt(s)); default
        :data:`DEFAULT_CURRENT_NOISE`.
    model_error : (float, float) or None, optional
        Relative errors of the model's accelerations without thrust and of
        its thrust's (e.g. ``(0.2, 0.2)`` for numbers known to 20 %): the
        process noise grows with them (see the module docstring).  Default
        ``None``: the constant ``process_noise`` alone.
    model_error_time : float, optional
        How long (s) such a model error stays the same; default 1.
    vertical_current : bool, optional
        Estimate the down component too (default ``False``: it stays at
        ``current0[2]``; a horizontal current is what a vehicle meets).
    estimate0 : array (12,), optional
        Prior mean of the 12-vector; default zeros.
    current0 : 3 floats, optional
        Prior mean of the current (NED, m/s); default the model's own
        ``params.current``.
    initial_std : array (12 + n_current,), optional
        Prior standard deviations; default :data:`DEFAULT_INITIAL_STD`.
    gate : float or None, optional
        Probability of the chi-square gate on each sample's normalised
        innovation (default 0.999); ``None``: accept every sample.  A
        sensor with a zero noise (perfect) is never gated.
    max_rejections : int, optional
        After this many samples of one sensor rejected in a row, the next is
        used anyway (counted as ``forced``): then the filter, not the sensor,
        is likely wrong, and a gate must not lock it out.  Default 10.
    max_step : float, optional
        Longest prediction step (s); default 0.1.
    thrust_time_constant : float or None, optional
        The thrusters' first-order time constant (s) as the filter takes it:
        the thrust it predicts with follows the commanded thrust through
        ``df/dt = (u - f) / T``, not at once.  Each prediction step (at most
        ``T / 2`` long with it) uses the exact mean of that thrust over the
        step, so the impulse over a period is exact.  Default ``None``: the
        commanded thrust at once, as the controller's model takes it.  A
        vehicle whose thrusters lag should not have the filter read the
        lag's delay as water (docs/mpc.md).  With ``estimate_thrust_lag`` it is
        the prior's median instead (default :data:`DEFAULT_THRUST_LAG_PRIOR`).
    estimate_thrust_lag : bool, optional
        Estimate the thrusters' time constant with the state: the filter's
        state gains the delivered thrusts (N) and the log of the time
        constant (:func:`make_lag_prediction`), a constant, from the prior
        ``thrust_time_constant`` with ``thrust_lag_std`` (the standard
        deviation of its log).  Prediction steps are then at most
        :data:`LAG_ESTIMATE_STEP` long.  Default ``False``.
    thrust_lag_std : float, optional
        Prior standard deviation of the log of the time constant; default 1
        (a factor of e either way).
    estimate_params : dict or None, optional
        Some of the vehicle's numbers to estimate with the state, each as a
        factor on the model's value: ``{name: sd}`` where ``name`` is a key of
        :func:`~uv_casadi.model.vector.parameter_layout` (all its entries
        scaled by one factor, e.g. ``"hydrodynamics.added_mass"``) or one of its
        entries (``"hydrostatics.r_b[2]"``, the centre of buoyancy's height
        with the centre of gravity at the origin), and ``sd`` the prior
        standard deviation of the factor (0.2 for a number known to about
        20 %).  The factors start at 1 and are constants; the prediction steps
        the model on the numbers they give (:func:`make_param_prediction`).
        With ``estimate_thrust_lag`` the filter learns both.  Default ``None``.
        The model-error noise (``model_error``) stays that of the model's own
        numbers.
    compiled : bool or None, optional
        Compile the prediction to C (``None``: unless ``UV_CASADI_NO_COMPILE``
        is set).

    Attributes
    ----------
    state_ : numpy.ndarray, shape (n,)
        Set by :meth:`start`, as the attributes below: the estimate
        [12-vector; current], then with ``estimate_thrust_lag`` the delivered
        thrusts and log T, then with ``estimate_params`` the factors.
    covariance_ : numpy.ndarray, shape (n, n)
    time_ : float
        Time of the estimate (s).
    counts_ : dict
        Per sensor: samples ``used``, ``rejected`` by the gate, and
        ``forced`` through it after ``max_rejections``.
    thrust_actual_ : numpy.ndarray or None, shape (n_thrusters,)
        With ``thrust_time_constant`` or ``estimate_thrust_lag``: the thrust
        the filter takes the thrusters to deliver now (N), zero at
        :meth:`start`; else ``None``.
    thrust_time_constant_ : float or None
        The time constant (s) the filter predicts with: its estimate with
        ``estimate_thrust_lag``, else ``thrust_time_constant``.
    param_factors_ : dict or None
        With ``estimate_params``: each name's estimated factor; else ``None``.
    params_estimate_ : numpy.ndarray or None
        With ``estimate_params``: the model's parameter vector ``p`` with the
        estimated factors applied (``VehicleParams.from_vector`` makes a vehicle
        of it); else ``None``.
    """

    def __init__(
        self,
        model: VehicleModel,
        sensors: SensorSuite | None = None,
        *,
        process_noise: Any = DEFAULT_PROCESS_NOISE,
        current_noise: float = DEFAULT_CURRENT_NOISE,
        model_error: Any = None,
        model_error_time: float = 1.0,
        vertical_current: bool = False,
        estimate0: Any = None,
        current0: Any = None,
        initial_std: Any = None,
        gate: float | None = 0.999,
        max_rejections: int = 10,
        max_step: float = 0.1,
        thrust_time_constant: float | None = None,
        estimate_thrust_lag: bool = False,
        thrust_lag_std: float = 1.0,
        estimate_params: dict[str, float] | None = None,
        compiled: bool | None = None,
    ) -> None:
        self.model = model
        self.sensors = sensors
        self.process_noise = process_noise
        self.current_noise = current_noise
        self.model_error = model_error
        self.model_error_time = model_error_time
        self.vertical_current = vertical_current
        self.estimate0 = estimate0
        self.current0 = current0
        self.initial_std = initial_std
        self.gate = gate
        self.max_rejections = max_rejections
        self.max_step = max_step
        self.thrust_time_constant = thrust_time_constant
        self.estimate_thrust_lag = estimate_thrust_lag
        self.thrust_lag_std = thrust_lag_std
        self.estimate_params = estimate_params
        self.compiled = compiled

    @property
    def n_current(self) -> int:
        """Number of current components estimated (2, or 3 with ``vertical_current``)."""
        return 3 if self.vertical_current else 2

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the filter's states."""
        return EULER_STATE_NAMES + CURRENT_STATE_NAMES[: self.n_current]

    # -- start ----------------------------------------------------------------------
    def start(
        self,
        time: float = 0.0,
        measurements: Sequence[Measurement] = (),
        sensors: SensorSuite | None = None,
    ) -> ExtendedKalmanFilter:
        """Validate, build, and start from the prior updated by the first samples.

        Parameters
        ----------
        time : float, optional
            Time of the start (s).
        measurements : sequence of Measurement, optional
            Samples taken at ``time`` (any sensors, any missing).
        sensors : SensorSuite, optional
            The suite the samples come from, used when the filter was given
            none.

        Returns
        -------
        ExtendedKalmanFilter
            ``self``.
        """
        check_instance("model", self.model, VehicleModel, "from build_model()")
        if "current" not in self.model.terms:
            raise InputError(
                "model",
                f"must have the 'current' term to estimate the current; {self.model.name} has none",
            )
        if self.model.structure.lag:
            raise InputError(
                "model",
                "must have no thruster lag (its actual thrusts would be states to estimate)",
            )
        if not isinstance(self.vertical_current, bool):
            raise InputError(
                "vertical_current", f"must be True or False, got {self.vertical_current!r}"
            )
        suite = self.sensors if self.sensors is not None else sensors
        if suite is None:
            raise InputError("sensors", "must be given, to the filter or to start()")
        check_instance("sensors", suite, SensorSuite)
        nc = self.n_current
        n = 12 + nc
        noise = check_vector(
            "process_noise", self.process_noise, 6, unit="m/s/sqrt(s), rad/s/sqrt(s)",
            non_negative=True,
        )  # fmt: skip
        qc = check_number(
            "current_noise", self.current_noise, unit="m/s/sqrt(s)", non_negative=True
        )
        mean12 = check_state("estimate0", self.estimate0)
        current0 = (
            np.array(self.model.params.current, dtype=float)
            if self.current0 is None
            else check_vector("current0", self.current0, 3, unit="m/s", what="[north, east, down]")
        )
        default_std = np.array(DEFAULT_INITIAL_STD[:12] + (DEFAULT_INITIAL_STD[12],) * nc)
        std0 = (
            default_std
            if self.initial_std is None
            else check_vector("initial_std", self.initial_std, n, non_negative=True)
        )
        if np.any(std0 <= 0):
            raise InputError("initial_std", f"must be positive, got {std0.tolist()}")
        gate = self.gate
        if gate is not None:
            gate = check_number("gate", gate, positive=True)
            if gate >= 1.0:
                raise InputError("gate", f"must be a probability below 1 (or None), got {gate!r}")
        self.max_step_ = check_number("max_step", self.max_step, unit="s", positive=True)
        lag = self.thrust_time_constant
        lag = None if lag is None else check_number(
            "thrust_time_constant", lag, unit="s", positive=True
        )  # fmt: skip
        if not isinstance(self.estimate_thrust_lag, bool):
            raise InputError(
                "estimate_thrust_lag", f"must be True or False, got {self.estimate_thrust_lag!r}"
            )
        learn = self.estimate_thrust_lag
        lag_std = check_number("thrust_lag_std", self.thrust_lag_std, positive=True)
        self._params: tuple[tuple[str, ...], tuple[tuple[int, ...], ...], np.ndarray] | None = None
        if self.estimate_params is not None:
            self._params = _param_groups(self.model, self.estimate_params)
        self._learn = learn
        self._lag = None if learn else lag
        self._actual = None if lag is None and not learn else np.zeros(self.model.n_thrusters)
        self.max_rejections_ = check_integer("max_rejections", self.max_rejections, minimum=1)
        time0 = check_number("time", time, unit="s")

        euler = self.model.with_kinematics("euler")
        key = (euler.structure, nc)
        params = self._params
        if params is not None:  # the numbers' factors as states (and the lag's, learning it)
            groups = params[1]
            fn = _PREDICTIONS.get(
                (key, "params", groups, learn),
                lambda: make_param_prediction(euler, groups, nc, lag=learn),
            )
            kernel_key: tuple[Any, ...] = (key, "params", groups, learn, self.compiled)
        elif learn:  # the prediction with the delivered thrusts and log T as states
            fn = _PREDICTIONS.get((key, "lag"), lambda: make_lag_prediction(euler, nc))
            kernel_key = (key, "lag", self.compiled)
        else:
            fn = _PREDICTIONS.get(key, lambda: make_prediction(euler, nc))
            kernel_key = (key, self.compiled)
        self._predict = _KERNELS.get(kernel_key, lambda: FunctionKernel(fn, self.compiled))
        self._derived = np.array(euler.numbers, dtype=float)
        # the components of the current not estimated are current0's, as current_estimate says
        self._derived[euler.parametric.derived.slice_of("current")] = current0
        # what the prediction's last input is: the derived numbers, or p for the factors
        if params is None:
            self._numbers = self._derived
        else:
            self._numbers = np.array(euler.p, dtype=float)
            self._numbers[euler.parametric.layout.entry("environment.current").slice] = current0
        self._qc = np.concatenate([np.zeros(6), noise**2, np.full(nc, qc**2)])
        self._error: tuple[Any, float, float] | None = None
        if self.model_error is not None:
            e_h, e_t = check_vector("model_error", self.model_error, 2, non_negative=True,
                                    what="(hydrodynamic, thrust) relative errors")  # fmt: skip
            span = check_number("model_error_time", self.model_error_time, unit="s",
                                positive=True)  # fmt: skip
            err_fn = _ERRORS.get(key, lambda: make_model_error(euler, nc))
            # compiled as the prediction is: interpreted, this call cost more than it
            err = _ERROR_KERNELS.get(
                (key, self.compiled), lambda: FunctionKernel(err_fn, self.compiled)
            )
            self._error = (err, float(e_h), float(e_t))
            self._error_span = span
        self._gate_probability = gate
        self._thresholds: dict[int, float] = {}
        self.sensors_ = suite
        self.current_fixed_ = current0[nc:].copy()
        self.state_ = np.concatenate([mean12, current0[:nc]])
        self.state_[3:6] = _wrap(self.state_[3:6])
        self.covariance_ = np.diag(std0**2)
        self._m = n
        if learn:  # the delivered thrusts (at rest at the start) and log T
            nt = self.model.n_thrusters
            tau0 = DEFAULT_THRUST_LAG_PRIOR if lag is None else lag
            self.state_ = np.concatenate([self.state_, np.zeros(nt), [math.log(tau0)]])
            cov = np.zeros((n + nt + 1, n + nt + 1))
            cov[:n, :n] = self.covariance_
            cov[n : n + nt, n : n + nt] = np.eye(nt) * NOISE_FLOOR**2
            cov[-1, -1] = lag_std**2
            self.covariance_ = cov
            self._qc = np.concatenate([self._qc, np.zeros(nt + 1)])
            n = n + nt + 1
        self._factors_at = n  # after the lag's states, if any
        if params is not None:  # the factors, at 1, with their prior sds; constants
            nf = len(params[0])
            # p's entries, and which factor (1 + its index; 0: none) scales each
            self._p0 = np.array(self.model.p, dtype=float)
            self._factor_of = np.zeros(self._p0.size, dtype=int)
            for j, group in enumerate(params[1]):
                self._factor_of[list(group)] = j + 1
            self.state_ = np.concatenate([self.state_, np.ones(nf)])
            cov = np.zeros((n + nf, n + nf))
            cov[:n, :n] = self.covariance_
            cov[n:, n:] = np.diag(params[2] ** 2)
            self.covariance_ = cov
            self._qc = np.concatenate([self._qc, np.zeros(nf)])
            n = n + nf
        self.time_ = time0
        self.counts_ = {name: {"used": 0, "rejected": 0, "forced": 0} for name in suite.names}
        self._streak = dict.fromkeys(suite.names, 0)
        self._perfect = {name: bool(np.any(suite[name].std == 0)) for name in suite.names}
        # per sensor what an update reads: its model, outputs, variances, angle outputs
        self._rows_of: dict[str, tuple[Any, int, np.ndarray, tuple[int, ...]]] = {}
        for name in suite.names:
            sensor = suite[name]
            model = sensor.model()
            var = np.maximum(sensor.std, NOISE_FLOOR) ** 2
            angles = tuple(int(i) for i in np.flatnonzero(model.angles))
            self._rows_of[name] = (model, len(sensor.outputs), var, angles)
        self._eye = np.eye(n)
        self._diag_n = np.zeros((n, n))  # np.diag's matrices, refilled: see _diag
        self._diag_m: dict[int, np.ndarray] = {}
        if measurements:
            self._update(measurements, iterations=3, gated=False)
        return self

    # -- prediction -----------------------------------------------------------------
    def predict(self, thrust: Any, dt: float) -> None:
        """Propagate the estimate and its covariance over ``dt`` (s) under ``thrust`` (N) held.

        ``thrust`` is the commanded thrust (the filter does not know the
        plant's thruster errors).  ``dt = 0`` does nothing.
        """
        if dt < 0 or not math.isfinite(dt):
            raise InputError("dt", f"must be a non-negative finite time step (s), got {dt!r}")
        if dt == 0:
            return
        lag, learn, m = self._lag, self._learn, self._m
        nt = self._factors_at - m - 1 if learn else 0  # the delivered thrusts, learning the lag
        longest = self.max_step_
        if lag is not None:
            longest = min(longest, 0.5 * lag)
        elif learn:
            longest = min(longest, LAG_ESTIMATE_STEP)
        count = max(1, math.ceil(dt / longest - 1e-9))
        h = dt / count
        thrust = command = np.asarray(thrust, dtype=float)
        if lag is not None:
            decay = math.exp(-h / lag)
            share = lag / h * (1.0 - decay)  # mean of exp(-t / lag) over the step
            actual = self._actual
            assert actual is not None
        s, cov = self.state_, self.covariance_
        qc = self._qc
        diag = self._diag_n
        for _ in range(count):
            if lag is not None:  # the lagged thrust's mean over the step, then its end
                thrust = command + (actual - command) * share
                actual = command + (actual - command) * decay
            elif learn and self._error is not None:  # the noise at the estimated mean thrust
                tau = math.exp(s[m + nt])
                thrust = command + (s[m : m + nt] - command) * (
                    tau / h * (1.0 - math.exp(-h / tau))
                )
            if self._error is not None:
                qc = self._noise_at(s, thrust)
            s_next, jac = self._predict(s, command if learn else thrust, h, self._numbers)
            fq = jac * qc
            diag.flat[:: diag.shape[0] + 1] = qc  # np.diag(qc), zeros off the diagonal
            cov = jac @ cov @ jac.T + 0.5 * h * (fq @ jac.T + diag)
            s = np.array(s_next)
        _wrap_at(s, (3, 4, 5))
        self.state_ = s
        self.covariance_ = 0.5 * (cov + cov.T)
        self.time_ += dt
        if lag is not None:
            self._actual = actual

    def _noise_at(self, s: np.ndarray, thrust: np.ndarray) -> np.ndarray:
        """The continuous process noise at the estimate ``s`` under ``thrust``."""
        assert self._error is not None
        fn, e_h, e_t = self._error
        hydro, part = fn(s[: self._m], thrust, self._derived)
        scale = e_h * np.abs(np.asarray(hydro).ravel()) + e_t * np.abs(np.asarray(part).ravel())
        qc = self._qc.copy()
        qc[6:12] += scale**2 * self._error_span
        return qc

    def predict_to(self, thrust: Any, time: float) -> None:
        """Propagate to ``time`` (s), not before :attr:`time_` (a rounding's worth is forgiven).

        The clock lands on ``time`` exactly, so samples stamped on a grid
        are met on it.
        """
        dt = time - self.time_
        if dt < 0:
            if dt < -1e-9 * max(1.0, abs(time)):
                raise InputError(
                    "time", f"must not be before the estimate's time {self.time_:g} s, got {time:g}"
                )
            dt = 0.0
        self.predict(thrust, dt)
        self.time_ = float(time)

    # -- update ---------------------------------------------------------------------
    def update(self, measurements: Sequence[Measurement]) -> list[bool]:
        """Correct the estimate with samples taken now (at :attr:`time_`).

        Parameters
        ----------
        measurements : sequence of Measurement
            Any of the suite's sensors, at most one sample each is usual.

        Returns
        -------
        list of bool
            Whether each sample was used (``False``: rejected by the gate).
        """
        return self._update(measurements, iterations=1, gated=self._gate_probability is not None)

    def _threshold(self, m: int) -> float:
        t = self._thresholds.get(m)
        if t is None:
            assert self._gate_probability is not None
            t = self._thresholds[m] = float(chdtri(m, 1.0 - self._gate_probability))
        return t

    def _update(
        self, measurements: Sequence[Measurement], *, iterations: int, gated: bool
    ) -> list[bool]:
        s0, cov = self.state_, self.covariance_
        rows: list[tuple[str, Any, np.ndarray, np.ndarray, tuple[int, ...]]] = []
        rows_of = self._rows_of
        for meas in measurements:
            if not isinstance(meas, Measurement):
                raise InputError(
                    "measurements", f"must hold Measurement objects, got {type(meas).__name__}"
                )
            known = rows_of.get(meas.sensor)
            if known is None:
                self.sensors_[meas.sensor]  # its own error: not a sensor of the suite
                raise RuntimeError(f"internal error: no update rows for {meas.sensor!r}")
            model, size, var, angles = known
            value = np.asarray(meas.value, dtype=float).reshape(-1)
            if value.size != size or not np.isfinite(value).all():
                raise InputError(
                    "measurements",
                    f"holds a {meas.sensor} sample of {value.size} values or a non-finite one; "
                    f"expected {size} finite values",
                )
            rows.append((meas.sensor, model, value, var, angles))
        used = [True] * len(rows)
        if not rows:
            return used
        resid, hf, r_diag = self._linearise(rows, s0)
        hp = hf @ cov  # H P, the left factor of H P H^T (Python's @ groups from the left)
        innov = hp @ hf.T + self._diag(r_diag)
        if gated:
            k = 0
            for i, (name, _, value, _, _) in enumerate(rows):
                block = slice(k, k + value.size)
                k += value.size
                if self._perfect[name]:
                    continue  # the truth is never an outlier
                r = resid[block]
                if r.size == 1:
                    nis = float(r[0] * r[0] / innov[block, block][0, 0])
                else:
                    nis = float(r @ _solve(innov[block, block], r))
                if nis <= self._threshold(r.size):
                    self._streak[name] = 0
                elif self._streak[name] + 1 >= self.max_rejections_:
                    self._streak[name] = 0  # the filter, not the sensor, is likely wrong
                    self.counts_[name]["forced"] += 1
                else:
                    self._streak[name] += 1
                    used[i] = False
            if not all(used):
                rows = [row for row, ok in zip(rows, used, strict=True) if ok]
                if rows:
                    resid, hf, r_diag = self._linearise(rows, s0)
                    hp = hf @ cov
                    innov = hp @ hf.T + self._diag(r_diag)
        for meas, ok in zip(measurements, used, strict=True):
            self.counts_[meas.sensor]["used" if ok else "rejected"] += 1
        if not rows:
            return used
        s = s0
        for it in range(iterations):  # iterated EKF: relinearise at the new estimate
            if it:
                resid, hf, r_diag = self._linearise(rows, s)
                resid = resid + hf @ (s - s0)
                hp = hf @ cov
                innov = hp @ hf.T + self._diag(r_diag)
            gain = _solve(innov, hp).T  # P H^T S^-1 (S, P symmetric)
            s = s0 + gain @ resid
        joseph = self._eye - gain @ hf
        cov = joseph @ cov @ joseph.T + (gain * r_diag) @ gain.T
        _wrap_at(s, (3, 4, 5))
        self.state_ = s
        self.covariance_ = 0.5 * (cov + cov.T)
        return used

    def _diag(self, values: np.ndarray) -> np.ndarray:
        """``np.diag(values)`` in a matrix of this size kept for it (valid until the next
        call of the same size: add it at once)."""
        m = values.size
        out = self._diag_m.get(m)
        if out is None:
            out = self._diag_m[m] = np.zeros((m, m))
        out.flat[:: m + 1] = values
        return out

    def _linearise(
        self,
        rows: Sequence[tuple[str, Any, np.ndarray, np.ndarray, tuple[int, ...]]],
        s: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked residuals y - h(s) (angles wrapped), Jacobians (m, n) and variances."""
        if len(rows) == 1:  # one sensor: its own arrays, no stacking
            _, model, value, var, angles = rows[0]
            y_hat, jac = model.evaluate(s)
            r = value - y_hat
            _wrap_at(r, angles)
            hf = np.zeros((value.size, s.size))
            hf[:, :12] = jac
            return r, hf, var
        m = sum(row[2].size for row in rows)
        resid = np.empty(m)
        hf = np.zeros((m, s.size))
        k = 0
        for _, model, value, _, angles in rows:
            y_hat, jac = model.evaluate(s)
            size = value.size
            r = value - y_hat
            _wrap_at(r, angles)
            resid[k : k + size] = r
            hf[k : k + size, :12] = jac
            k += size
        return resid, hf, np.concatenate([row[3] for row in rows])

    # -- reading the estimate ---------------------------------------------------------
    @property
    def estimate(self) -> np.ndarray:
        """The estimated 12-vector [eta; nu] (a copy)."""
        return self.state_[:12].copy()

    @property
    def current_estimate(self) -> np.ndarray:
        """The estimated current (NED, m/s), shape (3,); unestimated components fixed."""
        return np.concatenate([self.state_[12 : self._m], self.current_fixed_])

    @property
    def thrust_actual_(self) -> np.ndarray | None:
        """The thrust (N) the filter takes the thrusters to deliver now, or ``None``."""
        if self._learn:
            return np.array(self.state_[self._m : self._factors_at - 1])
        return None if self._actual is None else self._actual.copy()

    @property
    def thrust_time_constant_(self) -> float | None:
        """The thrusters' time constant (s) the filter predicts with, or ``None``."""
        return math.exp(float(self.state_[self._factors_at - 1])) if self._learn else self._lag

    @property
    def param_factors_(self) -> dict[str, float] | None:
        """With ``estimate_params``: each name's estimated factor on the model's value."""
        if self._params is None:
            return None
        names = self._params[0]
        return {
            name: float(k) for name, k in zip(names, self.state_[self._factors_at :], strict=True)
        }

    @property
    def param_priors_(self) -> dict[str, float] | None:
        """With ``estimate_params``: each name's prior standard deviation, as checked."""
        if self._params is None:
            return None
        return {name: float(sd) for name, sd in zip(self._params[0], self._params[2], strict=True)}

    @property
    def params_estimate_(self) -> np.ndarray | None:
        """With ``estimate_params``: the model's ``p`` with the estimated factors applied."""
        if self._params is None:
            return None
        scale = np.concatenate([[1.0], self.state_[self._factors_at :]])
        out: np.ndarray = self._p0 * scale[self._factor_of]
        return out

    @property
    def is_compiled(self) -> bool:
        """Whether the prediction runs as compiled C (known after :meth:`start`)."""
        return bool(self._predict.is_compiled)

    @property
    def std_(self) -> np.ndarray:
        """Standard deviations of the estimate, shape (n,)."""
        return np.sqrt(self.covariance_.diagonal())
