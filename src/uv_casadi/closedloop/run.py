"""Run plant, sensors and estimator together under a thrust law: :func:`run_closed_loop`.

One control period at a time::

    thrust_k = law(t_k, estimate)            (or row k of a profile)
    plant: m steps of dt under thrust_k      (its own gain, lag, current, disturbance)
    sensors: the samples that fall in (t_k, t_k+1], from the true states at their times
    estimator: predict to each sample time, update with the samples there; predict to t_k+1

The law sees only the estimate; the estimator sees only the commanded
thrust and the samples; the plant sees only the commanded thrust.  Every
random draw (current walk, disturbance, sensor noise and drop-outs) comes
from ``numpy.random.SeedSequence(seed)``, so a run is reproducible from its
seed.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InputError
from ..simulation.runner import steps_for
from ..validation import check_instance, check_integer, check_number, check_vector
from .estimator import ExtendedKalmanFilter
from .plant import Plant
from .result import ClosedLoopResult
from .sensorfile import resolve_sensors
from .sensors import SensorSuite

__all__ = ["run_closed_loop"]

ThrustLaw = Callable[[float, np.ndarray], Any]


def _thrust_law(thrust: Any, n_thr: int, n_periods: int) -> tuple[ThrustLaw | None, np.ndarray]:
    if callable(thrust):
        return thrust, np.empty((0, n_thr))
    expected = f"must be {n_thr} numbers (N), an (n_periods, {n_thr}) profile or a function"
    if isinstance(thrust, (str, bytes, bool)):
        raise InputError("thrust", f"{expected}, got {thrust!r}")
    try:
        arr = np.array(thrust, dtype=float)
    except (TypeError, ValueError):
        raise InputError("thrust", f"{expected}, got {thrust!r}") from None
    if arr.ndim == 1:
        arr = check_vector("thrust", arr, n_thr, unit="N")
        return None, np.tile(arr, (n_periods, 1))
    if arr.ndim != 2 or arr.shape != (n_periods, n_thr):
        raise InputError(
            "thrust",
            f"as a profile must have one row per control period, shape ({n_periods}, {n_thr}), "
            f"got {arr.shape}",
        )
    if not np.all(np.isfinite(arr)):
        raise InputError("thrust", "must be finite, got a NaN or infinite value")
    return None, arr


def run_closed_loop(
    plant: Plant,
    sensors: SensorSuite | str | os.PathLike[str] | None,
    estimator: ExtendedKalmanFilter,
    thrust: Any,
    t_final: float,
    *,
    period: float = 0.1,
    x0: Any = None,
    seed: int | None = None,
) -> ClosedLoopResult:
    """Run the plant, its sensors and the estimator under a thrust law.

    Parameters
    ----------
    plant : Plant
        The true vehicle (reset here from ``x0`` and the seed).
    sensors : SensorSuite, "default", "perfect", path or None
        The sensors on board (``None``: the default suite).
    estimator : ExtendedKalmanFilter
        The estimator on the controller's model (started here from the
        samples at t = 0).
    thrust : array (n_thrusters,), array (n_periods, n_thrusters) or callable
        Commanded thrust (N): constant, one row per control period, or a
        feedback law ``thrust(t, estimate)`` of the time (s) and the
        estimated 12-vector (e.g. an
        :class:`~uv_casadi.analysis.Autopilot`), held over the period.
    t_final : float
        Duration (s), a whole number of periods.
    period : float, optional
        Control period (s), a whole number of the plant's steps; default 0.1.
    x0 : array (12,), optional
        True initial state (the estimator is not told it).
    seed : int or None, optional
        Seeds every random draw (:class:`numpy.random.SeedSequence`).

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    InputError
        On bad arguments, naming them.
    NonFiniteStateError
        When the plant's state goes non-finite.
    """
    check_instance("plant", plant, Plant)
    check_instance("estimator", estimator, ExtendedKalmanFilter)
    suite = resolve_sensors(sensors)
    t_final = check_number("t_final", t_final, unit="s", positive=True)
    period = check_number("period", period, unit="s", positive=True)
    if seed is not None:
        check_integer("seed", seed, minimum=0)
    plant_seed, sensor_seed = np.random.SeedSequence(seed).spawn(2)
    plant.reset(x0, plant_seed)
    dt = plant.dt_
    m = steps_for(period, dt, name="period")
    n_periods = steps_for(t_final, period)
    n_thr = plant.model_.n_thrusters
    if estimator.model.n_thrusters != n_thr:
        raise InputError(
            "estimator",
            f"has a model of {estimator.model.n_thrusters} thrusters, the plant {n_thr}",
        )
    law, profile = _thrust_law(thrust, n_thr, n_periods)
    schedule = suite.schedule(n_periods * m, dt, sensor_seed)

    truth0 = plant.truth
    estimator.start(0.0, schedule.measurements(0, 0, truth0[None, :]), suite)
    # the 12-vector and the current (a filter's further states, e.g. an estimated thrust
    # lag, are its own; their last values are in the meta)
    n_est = 12 + estimator.n_current
    t = np.arange(n_periods + 1) * period
    truth = np.empty((n_periods + 1, 12))
    current = np.empty((n_periods + 1, 3))
    estimate = np.empty((n_periods + 1, n_est))
    covariance = np.empty((n_periods + 1, n_est, n_est))
    commanded = np.empty((n_periods, n_thr))
    track_actual = not plant.model_.delivers_commanded_thrust
    actual = np.empty((n_periods, n_thr)) if track_actual else None
    truth[0], current[0] = truth0, plant.current_
    estimate[0], covariance[0] = estimator.state_[:n_est], estimator.covariance_[:n_est, :n_est]
    wall0 = time.perf_counter()
    for k in range(n_periods):
        tk = k * period
        if law is None:
            fk = profile[k]
        else:
            fk = np.asarray(law(tk, estimator.estimate), dtype=float).reshape(-1)
            if fk.size != n_thr or not np.isfinite(fk).all():
                raise InputError(
                    "thrust",
                    f"as a function must return {n_thr} finite values, got {fk!r} at t = {tk:g} s",
                )
        commanded[k] = fk
        if actual is not None:
            actual[k] = plant.actual_thrust(fk)
        segment = plant._advance(fk, m)  # fk checked: finite, n_thr values
        first = k * m
        samples = schedule.measurements(first + 1, first + m, segment.euler_states[1:])
        i = 0
        while i < len(samples):
            j = i
            while j < len(samples) and samples[j].time == samples[i].time:
                j += 1
            estimator.predict_to(fk, samples[i].time)
            estimator.update(samples[i:j])
            i = j
        estimator.predict_to(fk, float(t[k + 1]))
        truth[k + 1] = segment.euler_states[-1]
        current[k + 1] = segment.current[-1]
        estimate[k + 1] = estimator.state_[:n_est]
        covariance[k + 1] = estimator.covariance_[:n_est, :n_est]
    wall = time.perf_counter() - wall0
    counts = schedule.counts()
    for name, c in estimator.counts_.items():
        counts.setdefault(name, {}).update(c)
    meta: dict[str, Any] = {
        "seed": seed,
        "period": period,
        "plant": {
            "model": plant.model_.describe(),
            "dt": dt,
            "params": plant.model_.params_dict(),
            "current": {
                "velocity": list(plant.ocean_current_.velocity),
                "walk": plant.ocean_current_.walk,
                "correlation_time": plant.ocean_current_.correlation_time,
            },
            "disturbance": plant.disturbance_.tolist(),
        },
        "estimator": {
            "model": estimator.model.describe(),
            "states": list(estimator.state_names),
            "process_noise": np.asarray(estimator.process_noise, dtype=float).tolist(),
            "current_noise": float(estimator.current_noise),
            "model_error": (
                None
                if estimator.model_error is None
                else np.asarray(estimator.model_error, dtype=float).tolist()
            ),
            "model_error_time": float(estimator.model_error_time),
            "thrust_time_constant": estimator.thrust_time_constant,
            "estimate_thrust_lag": estimator.estimate_thrust_lag,
            "thrust_time_constant_estimate": estimator.thrust_time_constant_,
            "estimate_params": estimator.param_priors_,
            "param_factors_estimate": estimator.param_factors_,
            "gate": estimator.gate,
        },
        "wall_time_s": wall,
    }
    return ClosedLoopResult(
        t=t, truth=truth, current=current, estimate=estimate, covariance=covariance,
        thrust=commanded, state_names=estimator.state_names, actual_thrust=actual,
        counts=counts, meta=meta,
    )  # fmt: skip
