"""Sensors: what each kind measures (closed forms, exact Jacobians), when, with what noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom, chi2

from uv_casadi import InputError
from uv_casadi.closedloop import (
    DEFAULT_SENSORS,
    Sensor,
    SensorSuite,
    measurement_model,
)
from uv_casadi.model.kinematics import rotation_matrices

JACOBIAN_RTOL, JACOBIAN_ATOL = 1e-6, 1e-8  # central differences of step 1e-6
EXACT_RTOL, EXACT_ATOL = 1e-12, 1e-12
PROBABILITY = 0.999  # two-sided bands of the statistical checks

STATE = np.array([3.0, -2.0, 5.0, 0.2, -0.3, 2.5, 1.0, 0.1, -0.05, 0.04, -0.02, 0.1])
ARM = (0.4, -0.05, 0.1)


def central_differences(fn: object, x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(x.size):
        d = np.zeros_like(x)
        d[i] = eps
        cols.append((fn(x + d) - fn(x - d)) / (2 * eps))  # type: ignore[operator]
    return np.column_stack(cols)


@pytest.mark.parametrize("kind", ["depth", "position", "ahrs", "gyro", "dvl", "state"])
def test_jacobian_is_exact(kind: str) -> None:
    arm = ARM if kind in ("depth", "position", "dvl") else (0.0, 0.0, 0.0)
    model = measurement_model(kind, arm)
    _, jac = model.evaluate(STATE)
    fd = central_differences(lambda x: model.evaluate(x)[0], STATE)
    np.testing.assert_allclose(jac, fd, rtol=JACOBIAN_RTOL, atol=JACOBIAN_ATOL)
    assert not model.function.has_free()
    assert model.function.name() == f"{kind}_measurement"


def test_lever_arms_in_closed_form() -> None:
    rot = rotation_matrices(STATE[None, 3:6])[0]
    arm = np.array(ARM)
    depth = measurement_model("depth", ARM).evaluate(STATE)[0]
    position = measurement_model("position", ARM).evaluate(STATE)[0]
    dvl = measurement_model("dvl", ARM).evaluate(STATE)[0]
    np.testing.assert_allclose(depth, [STATE[2] + (rot @ arm)[2]], rtol=EXACT_RTOL, atol=EXACT_ATOL)
    np.testing.assert_allclose(position, STATE[0:2] + (rot @ arm)[0:2], rtol=EXACT_RTOL,
                               atol=EXACT_ATOL)  # fmt: skip
    np.testing.assert_allclose(dvl, STATE[6:9] + np.cross(STATE[9:12], arm), rtol=EXACT_RTOL,
                               atol=EXACT_ATOL)  # fmt: skip
    assert measurement_model("dvl", ARM).linear  # v + omega x r is linear in the state
    assert not measurement_model("depth", ARM).linear
    assert measurement_model("depth").linear


def test_linear_models_agree_with_their_casadi_function() -> None:
    for kind in ("depth", "position", "ahrs", "gyro", "dvl", "state"):
        model = measurement_model(kind)
        y, jac = model.function(STATE)
        np.testing.assert_allclose(model.evaluate(STATE)[0], np.asarray(y).ravel(),
                                   rtol=EXACT_RTOL, atol=EXACT_ATOL)  # fmt: skip
        np.testing.assert_allclose(model.evaluate(STATE)[1], np.asarray(jac), rtol=0, atol=0)


def test_samples_fall_at_each_rate_on_the_grid() -> None:
    dt, n = 0.02, 1500  # 30 s
    suite = SensorSuite.default()
    sched = suite.schedule(n, dt, seed=4)
    for name in suite:
        rate = suite[name].rate
        steps = sched.steps[name]
        assert steps.size == math.floor(n * dt * rate) + 1
        k = np.arange(steps.size)
        assert np.all(np.abs(steps * dt - k / rate) <= dt / 2 + 1e-12)
        assert not sched.missing[name][0]  # every sensor reports at the start


def test_dropouts_follow_their_probability() -> None:
    sensor = Sensor("dvl", rate=10.0, noise=0.01, dropout=0.2)
    sched = SensorSuite({"dvl": sensor}).schedule(100000, 0.01, seed=5)
    lost = int(sched.missing["dvl"][1:].sum())
    trials = sched.missing["dvl"].size - 1
    lo, hi = binom.ppf([(1 - PROBABILITY) / 2, (1 + PROBABILITY) / 2], trials, 0.2)
    assert lo <= lost <= hi
    states = np.zeros((100001, 12))
    got = sched.measurements(0, 100000, states)
    assert len(got) == trials + 1 - lost


def test_noise_has_the_stated_standard_deviation() -> None:
    std = (0.01, 0.02, 0.05)
    suite = SensorSuite({"ahrs": Sensor("ahrs", rate=50.0, noise=std)})
    n = 40000  # plant steps of 0.02 s: one sample each
    truth = np.tile(STATE, (n + 1, 1))
    samples = suite.schedule(n, 0.02, seed=6).measurements(0, n, truth)
    values = np.array([m.value for m in samples])
    err = values - STATE[3:6]
    err = err - 2 * np.pi * np.round(err / (2 * np.pi))
    for j, s in enumerate(std):
        lo, hi = chi2.ppf([(1 - PROBABILITY) / 2, (1 + PROBABILITY) / 2], len(samples))
        assert lo < np.sum(err[:, j] ** 2) / s**2 < hi
    assert np.all(values > -np.pi) and np.all(values <= np.pi)  # angles wrapped


def test_measurements_in_time_order_then_suite_order() -> None:
    suite = SensorSuite.default()
    n = 100
    truth = np.tile(STATE, (n + 1, 1))
    got = suite.schedule(n, 0.01, seed=7).measurements(0, n, truth)
    keys = [(m.time, suite.names.index(m.sensor)) for m in got]
    assert keys == sorted(keys)
    assert {m.sensor for m in got if m.time == 0.0} == set(suite.names)


def test_perfect_sensor_hands_over_the_true_state() -> None:
    suite = SensorSuite.perfect(rate=10.0)
    truth = np.tile(STATE, (11, 1))
    got = suite.schedule(10, 0.1, seed=8).measurements(0, 10, truth)
    assert len(got) == 11
    for m in got:
        np.testing.assert_array_equal(m.value, STATE)


def test_runs_are_reproducible_and_streams_independent() -> None:
    n, dt = 500, 0.02
    truth = np.tile(STATE, (n + 1, 1))
    suite = SensorSuite.default()

    def gyro(s: SensorSuite, seed: int) -> np.ndarray:
        got = s.schedule(n, dt, seed=seed).measurements(0, n, truth)
        return np.array([m.value for m in got if m.sensor == "gyro"])

    np.testing.assert_array_equal(gyro(suite, 9), gyro(suite, 9))
    assert not np.array_equal(gyro(suite, 9), gyro(suite, 10))
    # another DVL rate leaves the gyro's draws alone
    np.testing.assert_array_equal(gyro(suite.replace("dvl", rate=2.0), 9), gyro(suite, 9))


def test_default_suite_is_the_documented_one() -> None:
    suite = SensorSuite.default()
    assert suite.names == ("depth", "ahrs", "gyro", "dvl", "position")
    assert suite["position"].rate == 1.0 and suite["dvl"].rate == 5.0
    assert suite["gyro"].rate == 20.0
    assert dict(suite.sensors) == DEFAULT_SENSORS
    assert SensorSuite() == suite


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"kind": "sonar", "rate": 1.0, "noise": 0.1}, "Sensor.kind"),
        ({"kind": "depth", "rate": 0.0, "noise": 0.1}, "Sensor.rate"),
        ({"kind": "depth", "rate": 1.0, "noise": -0.1}, "Sensor.noise"),
        ({"kind": "gyro", "rate": 1.0, "noise": (0.1, 0.1)}, "Sensor.noise"),
        ({"kind": "dvl", "rate": 1.0, "noise": 0.1, "dropout": 1.0}, "Sensor.dropout"),
        ({"kind": "ahrs", "rate": 1.0, "noise": 0.1, "lever_arm": (0.1, 0, 0)}, "Sensor.lever_arm"),
    ],
)
def test_bad_sensor_fields_are_named(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as err:
        Sensor(**kwargs)  # type: ignore[arg-type]
    assert err.value.argument == argument


def test_suite_refuses_what_is_not_a_sensor() -> None:
    with pytest.raises(InputError):
        SensorSuite({})
    with pytest.raises(InputError) as err:
        SensorSuite({"dvl": "fast"})  # type: ignore[dict-item]
    assert err.value.argument == "SensorSuite.sensors['dvl']"
    with pytest.raises(InputError) as err:
        SensorSuite.default()["sonar"]
    assert err.value.argument == "name"
    with pytest.raises(InputError) as err:
        SensorSuite.default().replace("dvl", speed=3.0)
    assert err.value.argument == "changes"


def test_a_suite_is_frozen_and_edited_by_copies() -> None:
    suite = SensorSuite.default()
    fewer = suite.with_sensor("position", None)
    assert "position" in suite and "position" not in fewer
    with pytest.raises(TypeError):
        suite.sensors["dvl"] = Sensor("dvl", rate=1.0, noise=0.1)  # type: ignore[index]
    assert suite.replace("dvl", rate=2.0)["dvl"].rate == 2.0 and suite["dvl"].rate == 5.0
