"""The closed loop's fast paths (plant, sensors, estimator) give the plain paths' numbers.

Each is held against the code it replaced, written out here as it was, or
against the public path that still validates: equal arrays to the bit, the
sign of every zero included.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uv_casadi import VehicleModel
from uv_casadi.closedloop import ExtendedKalmanFilter, Measurement, Plant, SensorSuite
from uv_casadi.closedloop.estimator import NOISE_FLOOR, _solve
from uv_casadi.closedloop.kernel import FunctionKernel
from uv_casadi.closedloop.sensors import _wrap, _wrap_at


def _same(a: Any, b: Any) -> bool:
    """Equal to the bit: the same values, NaNs in the same places, zeros of the same sign."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_wrap_in_place_is_wrap_to_the_bit() -> None:
    rng = np.random.default_rng(0)
    values = np.concatenate([
        rng.uniform(-40.0, 40.0, 3000), [0.0, -0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi],
        np.nextafter(np.pi, [0.0, 4.0]), [1e12, -1e12, np.nan, np.inf, -np.inf],
    ])  # fmt: skip
    got = values.copy()
    with np.errstate(invalid="ignore"):  # the infinite ones, as numpy's own
        _wrap_at(got, range(values.size))
        want = _wrap(values)
    assert _same(got, want)
    part = values[:10].copy()
    _wrap_at(part, (1, 4))  # only the indices given
    expect = values[:10].copy()
    expect[[1, 4]] = _wrap(values[[1, 4]])
    assert _same(part, expect)


def test_solve_is_numpy_s_to_the_bit_and_raises_as_it_does() -> None:
    rng = np.random.default_rng(1)
    for m in (1, 3, 12, 14):
        a = rng.normal(size=(m, m))
        a = a @ a.T + 1e-3 * np.eye(m)
        b2 = rng.normal(size=(m, 14))
        b1 = rng.normal(size=m)
        assert _same(_solve(a, b2), np.linalg.solve(a, b2))
        assert _same(_solve(a, b1), np.linalg.solve(a, b1))
    with pytest.raises(np.linalg.LinAlgError), np.errstate(invalid="ignore"):
        _solve(np.zeros((3, 3)), np.ones((3, 2)))


def test_kernel_inputs_without_conversion_are_the_converted_ones(
    full_model: VehicleModel,
) -> None:
    fn = full_model.with_kinematics("euler").parametric.actual_thrust
    kernel = FunctionKernel(fn, compiled=True)
    p = np.array(full_model.p, dtype=float)
    rng = np.random.default_rng(2)
    n_states = fn.numel_in(0)
    for _ in range(5):
        state, thrust = rng.normal(size=n_states), rng.normal(0.0, 30.0, 4)
        fast = np.array(kernel(state, thrust, p)[0])  # float64 1-D: copied as they are
        plain = np.array(kernel(state.tolist(), thrust.tolist(), p.tolist())[0])
        assert _same(fast, plain)


def _update_plain(
    ekf: ExtendedKalmanFilter, measurements: list[Measurement], gated: bool
) -> tuple[np.ndarray, np.ndarray, list[bool]]:
    """ExtendedKalmanFilter.update as it was (one iteration), on a copy of its state."""
    s0, cov = ekf.state_.copy(), ekf.covariance_.copy()
    streak = dict(ekf._streak)
    rows = []
    for meas in measurements:
        sensor = ekf.sensors_[meas.sensor]
        value = np.asarray(meas.value, dtype=float).reshape(-1)
        rows.append((meas.sensor, sensor.model(), value, np.maximum(sensor.std, NOISE_FLOOR) ** 2))

    def linearise(rows: list[Any], s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = sum(row[2].size for row in rows)
        resid, hf, k = np.empty(m), np.zeros((m, s.size)), 0
        for _, model, value, _ in rows:
            y_hat, jac = model.evaluate(s)
            r = value - y_hat
            if model.any_angle:
                r[model.angles] = _wrap(r[model.angles])
            resid[k : k + value.size] = r
            hf[k : k + value.size, :12] = jac
            k += value.size
        return resid, hf, np.concatenate([row[3] for row in rows])

    used = [True] * len(rows)
    resid, hf, r_diag = linearise(rows, s0)
    innov = hf @ cov @ hf.T + np.diag(r_diag)
    if gated:
        k = 0
        for i, (name, _, value, _) in enumerate(rows):
            block = slice(k, k + value.size)
            k += value.size
            if ekf._perfect[name]:
                continue
            r = resid[block]
            if r.size == 1:
                nis = float(r[0] * r[0] / innov[block, block][0, 0])
            else:
                nis = float(r @ np.linalg.solve(innov[block, block], r))
            if nis <= ekf._threshold(r.size) or streak[name] + 1 >= ekf.max_rejections_:
                streak[name] = 0  # accepted, or forced through
            else:
                streak[name] += 1
                used[i] = False
        if not all(used):
            rows = [row for row, ok in zip(rows, used, strict=True) if ok]
            if rows:
                resid, hf, r_diag = linearise(rows, s0)
                innov = hf @ cov @ hf.T + np.diag(r_diag)
    if not rows:
        return s0, cov, used
    gain = np.linalg.solve(innov, hf @ cov).T
    s = s0 + gain @ resid
    joseph = np.eye(s.size) - gain @ hf
    cov = joseph @ cov @ joseph.T + (gain * r_diag) @ gain.T
    s[3:6] = _wrap(s[3:6])
    return s, 0.5 * (cov + cov.T), used


def _predict_plain(
    ekf: ExtendedKalmanFilter, thrust: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """ExtendedKalmanFilter.predict as it was, on a copy of its state."""
    count = max(1, math.ceil(dt / ekf.max_step_ - 1e-9))
    h = dt / count
    s, cov = ekf.state_.copy(), ekf.covariance_.copy()
    qc = ekf._qc
    for _ in range(count):
        if ekf._error is not None:
            qc = ekf._noise_at(s, thrust)
        s_next, jac = ekf._predict(s, thrust, h, ekf._numbers)
        fq = jac * qc
        cov = jac @ cov @ jac.T + 0.5 * h * (fq @ jac.T + np.diag(qc))
        s = np.array(s_next)
    s[3:6] = _wrap(s[3:6])
    return s, 0.5 * (cov + cov.T)


@pytest.mark.parametrize("suite_name", ["perfect", "default"])
def test_filter_steps_are_the_plain_formulas_to_the_bit(
    full_model: VehicleModel, suite_name: str
) -> None:
    suite = SensorSuite.perfect() if suite_name == "perfect" else SensorSuite.default()
    ekf = ExtendedKalmanFilter(full_model, model_error=(0.2, 0.2), model_error_time=3.0)
    plant = Plant(disturbance=(0.02,) * 6).reset(seed=4)
    schedule = suite.schedule(600, plant.dt_, seed=5)
    ekf.start(0.0, schedule.measurements(0, 0, plant.truth[None, :]), suite)
    rng = np.random.default_rng(6)
    checked = 0
    for k in range(60):
        thrust = rng.normal(0.0, 5.0, 4)
        segment = plant.advance(thrust, 10)
        samples = schedule.measurements(10 * k + 1, 10 * k + 10, segment.euler_states[1:])
        if suite_name == "default" and k % 7 == 3 and samples:  # outliers, for the gate
            bad = samples[0]
            samples[0] = Measurement(bad.sensor, bad.time, bad.value + 50.0)
        times = [*sorted({m.time for m in samples}), 0.1 * (k + 1)]
        for t in times:
            dt = t - ekf.time_
            if dt > 0:
                want_s, want_cov = _predict_plain(ekf, thrust, dt)
                ekf.predict_to(thrust, t)
                assert _same(ekf.state_, want_s) and _same(ekf.covariance_, want_cov)
            now = [m for m in samples if m.time == t]
            if now:
                want_s, want_cov, want_used = _update_plain(ekf, now, gated=True)
                used = ekf.update(now)
                assert used == want_used
                assert _same(ekf.state_, want_s) and _same(ekf.covariance_, want_cov)
                checked += 1
    assert checked >= 60
    assert np.isfinite(ekf.covariance_).all() and np.isfinite(ekf.state_).all()
    rejected = sum(c["rejected"] for c in ekf.counts_.values())
    assert rejected > 0 or suite_name == "perfect"  # the gate was exercised


def _measurements_plain(schedule: Any, first: int, last: int, states: np.ndarray) -> list[Any]:
    """SensorSchedule.measurements as it was."""
    lo, hi = np.searchsorted(schedule._event_step, [first, last + 1])
    names = schedule.suite.names
    out = []
    for e in range(int(lo), int(hi)):
        step = int(schedule._event_step[e])
        which = int(schedule._event_sensor[e])
        model = schedule._models[which]
        value, _ = model.evaluate(states[step - first])
        value = value + schedule._noise[names[which]][schedule._event_sample[e]]
        if model.any_angle:
            value[model.angles] = _wrap(value[model.angles])
        out.append((names[which], step * schedule.dt, value))
    return out


def test_schedule_samples_are_the_plain_ones() -> None:
    rng = np.random.default_rng(7)
    suite = SensorSuite.default().with_sensor("truth", SensorSuite.perfect(20.0)["truth"])
    schedule = suite.schedule(400, 0.01, seed=8)
    for first, last in ((0, 0), (1, 10), (11, 20), (0, 400), (395, 400), (37, 81)):
        states = rng.normal(0.0, 4.0, (last - first + 1, 12))
        got = schedule.measurements(first, last, states)
        want = _measurements_plain(schedule, first, last, states)
        assert [(m.sensor, m.time) for m in got] == [(n, t) for n, t, _ in want]
        assert all(_same(m.value, v) for m, (_, _, v) in zip(got, want, strict=True))


def test_plant_advance_without_checks_is_the_checked_one() -> None:
    a = Plant(current=(0.1, -0.2, 0.0), disturbance=(0.01,) * 6).reset(seed=9)
    b = Plant(current=(0.1, -0.2, 0.0), disturbance=(0.01,) * 6).reset(seed=9)
    thrust = np.array([10.0, -5.0, 3.0, 20.0])
    for _ in range(5):
        sa, sb = a.advance(thrust, 10), b._advance(thrust, 10)
        assert _same(sa.euler_states, sb.euler_states) and _same(sa.current, sb.current)
    assert _same(a.state_, b.state_)
