"""The EKF: its prediction is the model's RK4 step with exact Jacobians; its update is Kalman's."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from uv_casadi import CompilerWarning, InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.closedloop import (
    ExtendedKalmanFilter,
    Measurement,
    Sensor,
    SensorSuite,
    make_lag_prediction,
    make_model_error,
    make_prediction,
)
from uv_casadi.closedloop.kernel import FunctionKernel
from uv_casadi.simulation import make_step

STEP_RTOL, STEP_ATOL = 1e-12, 1e-12  # the same RK4 step, two constructions
JACOBIAN_RTOL, JACOBIAN_ATOL = 1e-5, 1e-7  # central differences of step 1e-6
KALMAN_RTOL, KALMAN_ATOL = 1e-9, 1e-12

STATE = np.array([1.0, 2.0, 3.0, 0.05, -0.1, 0.7, 0.9, 0.05, -0.02, 0.01, 0.02, -0.05])
THRUST = np.array([3.0, 2.0, 4.0, 5.0])


def test_prediction_is_the_model_s_rk4_step_with_the_state_s_current(
    full_model: VehicleModel,
) -> None:
    current = np.array([0.15, -0.25, 0.0])
    fn = make_prediction(full_model, 2)
    assert fn.name() == "ekf_predict" and not fn.has_free()
    assert fn.name_in() == ["state", "thrust", "dt", "numbers"]
    numbers = full_model.with_kinematics("euler").numbers
    s = np.concatenate([STATE, current[:2]])
    nxt, _ = fn(s, THRUST, 0.05, numbers)
    # the independent path: the Euler model of a vehicle whose own current is that one
    euler = build_model(full_model.params.replace(current=tuple(current)), "full", "euler")
    ref = np.asarray(make_step(euler)(STATE, THRUST, 0.05)[0]).ravel()
    np.testing.assert_allclose(np.asarray(nxt).ravel()[:12], ref, rtol=STEP_RTOL, atol=STEP_ATOL)
    np.testing.assert_array_equal(np.asarray(nxt).ravel()[12:], current[:2])  # held


@pytest.mark.parametrize("n_current", [2, 3])
def test_prediction_jacobian_is_exact(full_model: VehicleModel, n_current: int) -> None:
    fn = make_prediction(full_model, n_current)
    numbers = full_model.with_kinematics("euler").numbers
    s = np.concatenate([STATE, [0.1, -0.2, 0.05][:n_current]])
    _, jac = fn(s, THRUST, 0.1, numbers)
    np.testing.assert_allclose(np.asarray(jac), _central_jacobian(fn, s, 0.1, numbers),
                               rtol=JACOBIAN_RTOL, atol=JACOBIAN_ATOL)  # fmt: skip


def _central_jacobian(fn: ca.Function, s: np.ndarray, dt: float, numbers: Any) -> np.ndarray:
    """d next_state / d state of a prediction Function by central differences (step 1e-6)."""
    eps = 1e-6
    cols = []
    for i in range(s.size):
        d = np.zeros(s.size)
        d[i] = eps
        hi = np.asarray(fn(s + d, THRUST, dt, numbers)[0]).ravel()
        lo = np.asarray(fn(s - d, THRUST, dt, numbers)[0]).ravel()
        cols.append((hi - lo) / (2 * eps))
    return np.column_stack(cols)


def test_kernel_compiled_matches_interpreted_and_keeps_matrix_layout() -> None:
    x = ca.SX.sym("x", 3)
    y = ca.SX.sym("y")
    mat = ca.vertcat(ca.horzcat(x[0], 2 * x[1]), ca.horzcat(3 * x[2], y), ca.horzcat(y * y, 1))
    fn = ca.Function("kernel_test", [x, y], [x * y, mat], ["x", "y"], ["v", "m"])
    compiled, interpreted = FunctionKernel(fn, compiled=True), FunctionKernel(fn, compiled=False)
    assert compiled.is_compiled and not interpreted.is_compiled
    args = (np.array([1.0, 2.0, 3.0]), 4.0)
    for a, b in zip(compiled(*args), interpreted(*args), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(compiled(*args)[1], [[1.0, 4.0], [9.0, 4.0], [16.0, 1.0]])


def started(model: VehicleModel, suite: SensorSuite, **kwargs: object) -> ExtendedKalmanFilter:
    return ExtendedKalmanFilter(model, suite, **kwargs).start(0.0)  # type: ignore[arg-type]


def test_update_is_the_kalman_posterior_for_a_linear_sensor(full_model: VehicleModel) -> None:
    suite = SensorSuite({"dvl": Sensor("dvl", rate=5.0, noise=(0.01, 0.02, 0.03),
                                       lever_arm=(0.3, 0.0, 0.1))})  # fmt: skip
    std0 = np.linspace(0.1, 1.4, 14)
    ekf = started(full_model, suite, estimate0=STATE, initial_std=std0)
    # a correlated prior: one prediction mixes the states
    ekf.predict(THRUST, 0.2)
    x, cov = ekf.state_.copy(), ekf.covariance_.copy()
    y = np.array([1.0, 0.1, 0.0])
    h_fn, jac = suite["dvl"].model().evaluate(x)
    hf = np.zeros((3, 14))
    hf[:, :12] = jac
    r_inv = np.diag(1 / np.array([0.01, 0.02, 0.03]) ** 2)
    post = np.linalg.inv(np.linalg.inv(cov) + hf.T @ r_inv @ hf)  # information form
    mean = x + post @ hf.T @ r_inv @ (y - h_fn)
    assert ekf.update([Measurement("dvl", ekf.time_, y)]) == [True]
    np.testing.assert_allclose(ekf.covariance_, post, rtol=KALMAN_RTOL, atol=KALMAN_ATOL)
    np.testing.assert_allclose(ekf.state_, mean, rtol=KALMAN_RTOL, atol=KALMAN_ATOL)
    np.testing.assert_array_equal(ekf.covariance_, ekf.covariance_.T)
    assert np.all(np.linalg.eigvalsh(ekf.covariance_) > 0)


def test_heading_residuals_are_wrapped(full_model: VehicleModel) -> None:
    suite = SensorSuite({"ahrs": Sensor("ahrs", rate=10.0, noise=0.01)})
    prior = STATE.copy()
    prior[5] = math.pi - 0.02
    ekf = started(full_model, suite, estimate0=prior)
    measured = np.array([STATE[3], STATE[4], -math.pi + 0.02])  # 0.04 rad away, across +-pi
    ekf.update([Measurement("ahrs", 0.0, measured)])
    moved = ekf.state_[5] - prior[5]
    moved -= 2 * math.pi * round(moved / (2 * math.pi))
    assert 0 < moved < 0.04 + 1e-12  # towards the sample the short way, not by -2 pi
    assert -math.pi < ekf.state_[5] <= math.pi


def test_missing_samples_change_nothing(full_model: VehicleModel) -> None:
    ekf = started(full_model, SensorSuite.default(), estimate0=STATE)
    x, cov = ekf.state_.copy(), ekf.covariance_.copy()
    assert ekf.update([]) == []
    ekf.predict(THRUST, 0.0)
    np.testing.assert_array_equal(ekf.state_, x)
    np.testing.assert_array_equal(ekf.covariance_, cov)


def test_gate_rejects_outliers_and_cannot_lock_the_filter_out(full_model: VehicleModel) -> None:
    suite = SensorSuite({"position": Sensor("position", rate=1.0, noise=1.0)})
    std0 = np.array([1.0] * 12 + [0.5] * 2)
    ekf = started(full_model, suite, estimate0=STATE, initial_std=std0, max_rejections=3)
    far = Measurement("position", 0.0, STATE[:2] + 50.0)
    assert ekf.update([far]) == [False]
    assert ekf.update([far]) == [False]
    assert ekf.counts_["position"] == {"used": 0, "rejected": 2, "forced": 0}
    assert ekf.update([far]) == [True]  # the third in a row is let through
    assert ekf.counts_["position"]["forced"] == 1
    ungated = started(full_model, suite, estimate0=STATE, initial_std=std0, gate=None)
    assert ungated.update([far]) == [True]


def test_a_perfect_sensor_is_never_gated(full_model: VehicleModel) -> None:
    std0 = np.array([0.01] * 12 + [0.5] * 2)
    ekf = started(full_model, SensorSuite.perfect(), estimate0=STATE, initial_std=std0)
    truth = STATE + 1.0
    assert ekf.update([Measurement("truth", 0.0, truth)]) == [True]
    wrapped = truth.copy()
    wrapped[3:6] -= 2 * np.pi * np.ceil((wrapped[3:6] - np.pi) / (2 * np.pi))
    np.testing.assert_allclose(ekf.estimate, wrapped, rtol=0, atol=1e-6)


def test_start_takes_the_first_samples(full_model: VehicleModel) -> None:
    suite = SensorSuite.default()
    samples = suite.schedule(0, 0.01, seed=1).measurements(0, 0, STATE[None, :])
    ekf = ExtendedKalmanFilter(full_model).start(0.0, samples, suite)
    std = ekf.std_
    err = ekf.estimate - STATE
    assert np.all(np.abs(err) < 5 * std[:12])  # each measured state near its sample
    assert np.all(std[:12] < 1.1)  # the sensors, not the broad prior, decide
    np.testing.assert_allclose(ekf.current_estimate, full_model.params.current, rtol=0, atol=1e-9)
    assert ekf.state_names[-2:] == ("current_north", "current_east")


def test_vertical_current_adds_a_state(full_model: VehicleModel) -> None:
    # interpreted: the fallback where no compiler works gives the same filter
    ekf = started(full_model, SensorSuite.default(), vertical_current=True, compiled=False)
    assert not ekf.is_compiled
    assert ekf.state_.size == 15 and ekf.state_names[-1] == "current_down"
    ekf.predict(THRUST, 0.25)  # three steps of at most max_step
    assert ekf.time_ == pytest.approx(0.25, rel=1e-12, abs=0)
    ekf.predict_to(THRUST, 0.3)
    assert ekf.time_ == 0.3  # the clock lands on the time asked
    cov = ekf.covariance_.copy()
    ekf.predict_to(THRUST, 0.3 - 1e-12)  # a rounding's worth before: nothing to predict
    np.testing.assert_array_equal(ekf.covariance_, cov)
    with pytest.raises(InputError) as err:
        ekf.predict_to(THRUST, 0.2)
    assert err.value.argument == "time"


@pytest.mark.parametrize(
    ("model_kwargs", "kwargs", "argument"),
    [
        ({"terms": "restoring"}, {}, "model"),
        ({"params": VehicleParams(thruster_time_constant=0.2)}, {}, "model"),
        ({}, {"gate": 1.5}, "gate"),
        ({}, {"process_noise": (0.1,) * 5}, "process_noise"),
        ({}, {"current_noise": -1.0}, "current_noise"),
        ({}, {"initial_std": (1.0,) * 12}, "initial_std"),
        ({}, {"estimate0": (0.0,) * 6}, "estimate0"),
        ({}, {"max_step": 0.0}, "max_step"),
        ({}, {"max_rejections": 0}, "max_rejections"),
        ({}, {"vertical_current": 1}, "vertical_current"),
        ({}, {"model_error": (0.2,)}, "model_error"),
        ({}, {"model_error": (0.2, -0.1)}, "model_error"),
        ({}, {"model_error": (0.2, 0.2), "model_error_time": 0.0}, "model_error_time"),
        ({}, {"thrust_time_constant": -0.1}, "thrust_time_constant"),
        ({}, {"estimate_thrust_lag": 1}, "estimate_thrust_lag"),
        ({}, {"estimate_thrust_lag": True, "thrust_lag_std": 0.0}, "thrust_lag_std"),
    ],
)
def test_bad_arguments_are_named_at_start(
    model_kwargs: dict[str, object], kwargs: dict[str, object], argument: str
) -> None:
    model = build_model(**{"terms": "full", **model_kwargs})  # type: ignore[arg-type]
    ekf = ExtendedKalmanFilter(model, SensorSuite.default(), **kwargs)  # type: ignore[arg-type]
    with pytest.raises(InputError) as err:
        ekf.start(0.0)
    assert err.value.argument == argument


def test_bad_samples_are_named(full_model: VehicleModel) -> None:
    ekf = started(full_model, SensorSuite.default())
    with pytest.raises(InputError) as err:
        ekf.update([Measurement("sonar", 0.0, np.zeros(1))])
    assert err.value.argument == "name"
    with pytest.raises(InputError) as err:
        ekf.update([Measurement("dvl", 0.0, np.zeros(2))])
    assert err.value.argument == "measurements"
    with pytest.raises(InputError) as err:
        ekf.predict(THRUST, -0.1)
    assert err.value.argument == "dt"
    with pytest.raises(InputError) as err:
        ExtendedKalmanFilter(full_model).start(0.0)
    assert err.value.argument == "sensors"


def test_without_a_compiler_the_kernel_warns_and_interprets(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))  # a cold cache
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    x = ca.SX.sym("x", 2)
    fn = ca.Function("kernel_nocc", [x], [2 * x], ["x"], ["y"])
    with pytest.warns(CompilerWarning, match="no C compiler"):
        kernel = FunctionKernel(fn, compiled=True)
    assert not kernel.is_compiled
    np.testing.assert_array_equal(kernel(np.array([1.0, 2.0]))[0], [2.0, 4.0])


def test_model_error_splits_the_model_s_acceleration_into_hydrodynamics_and_thrust(
    full_model: VehicleModel,
) -> None:
    """``hydro + thrust_part`` is the model's own d nu/dt (the other path: the Euler model of
    a vehicle in that current); the thrust's part is linear in the thrust, the rest is not
    touched by it; at rest, level, in still water with W = B, nothing but thrust acts."""
    current = np.array([0.15, -0.25, 0.0])
    fn = make_model_error(full_model, 2)
    assert fn.name() == "ekf_model_error" and fn.name_out() == ["hydro", "thrust_part"]
    numbers = full_model.with_kinematics("euler").numbers
    s = np.concatenate([STATE, current[:2]])
    hydro, part = (np.asarray(v).ravel() for v in fn(s, THRUST, numbers))
    euler = build_model(full_model.params.replace(current=tuple(current)), "full", "euler")
    np.testing.assert_allclose(hydro + part, euler.rhs(STATE, THRUST)[6:12], rtol=1e-12,
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(hydro, euler.rhs(STATE, np.zeros(4))[6:12], rtol=1e-12,
                               atol=1e-12)  # fmt: skip
    hydro2, part2 = (np.asarray(v).ravel() for v in fn(s, 2 * THRUST, numbers))
    np.testing.assert_allclose(part2, 2 * part, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(hydro2, hydro, rtol=0, atol=0)
    rest = np.zeros(14)
    hydro0, _ = (np.asarray(v).ravel() for v in fn(rest, THRUST, numbers))
    np.testing.assert_allclose(hydro0, 0.0, atol=1e-12)


def test_model_error_loosens_the_filter_in_a_manoeuvre_and_not_at_rest(
    full_model: VehicleModel,
) -> None:
    """At rest in still water with no thrust the model has nothing to be wrong about: the
    prediction is the constant-noise filter's exactly.  Fast and turning under thrust, the
    velocity covariance grows by the model's 20 % of its accelerations (in surge, where the
    thrust and the drag are largest, by more than ten times the constant noise's share)."""
    suite = SensorSuite.default()
    rest = np.zeros(12)
    fast = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.3, 2.0, 0.1, 0.0, 0.0, 0.0, 0.3])
    covs = {}
    for name, state, thrust in (("rest", rest, np.zeros(4)), ("fast", fast, 3 * THRUST)):
        for error in (None, (0.2, 0.2)):
            ekf = started(full_model, suite, estimate0=state, initial_std=(0.01,) * 14,
                          process_noise=(0.005,) * 3 + (0.002,) * 3, model_error=error)  # fmt: skip
            ekf.predict(thrust, 0.1)
            covs[name, error is None] = np.diag(ekf.covariance_)[6:12]
    np.testing.assert_array_equal(covs["rest", False], covs["rest", True])
    added = covs["fast", False] - covs["fast", True]  # what the model's error adds
    assert np.all(added >= -1e-15)
    assert added[0] > 10 * 0.005**2 * 0.1  # ten times the constant noise's share in surge


def test_model_error_compiled_is_the_interpreted_filter(full_model: VehicleModel) -> None:
    """The model error's accelerations are a compiled kernel as the prediction is (where a
    compiler works): the filter's covariance after a manoeuvre is the interpreted one's, bit
    for bit."""
    suite = SensorSuite.default()
    fast = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.3, 2.0, 0.1, 0.0, 0.0, 0.0, 0.3])
    out = []
    for compiled in (True, False):
        ekf = started(full_model, suite, estimate0=fast, initial_std=(0.01,) * 14,
                      model_error=(0.2, 0.2), compiled=compiled)  # fmt: skip
        for k in range(5):
            ekf.predict((1.0 + 0.5 * k) * THRUST, 0.1)
        assert ekf._error is not None
        out.append((ekf.state_.copy(), ekf.covariance_.copy(), ekf._error[0].is_compiled))
    (s_c, p_c, is_c), (s_i, p_i, is_i) = out
    assert not is_i
    if not is_c:
        pytest.skip("no C compiler")
    np.testing.assert_array_equal(s_c, s_i)
    np.testing.assert_array_equal(p_c, p_i)


def test_the_filter_s_lagged_thrust_is_the_first_order_closed_form(
    full_model: VehicleModel,
) -> None:
    """With ``thrust_time_constant`` T the filter's thrust after t of a command u held from
    rest is u (1 - exp(-t / T)), however the interval is cut into predictions."""
    u, tau = np.array([4.0, -2.0, 1.0, 3.0]), 0.1
    one = started(full_model, SensorSuite.perfect(), thrust_time_constant=tau)
    np.testing.assert_array_equal(one.thrust_actual_, np.zeros(4))  # at rest at start
    one.predict(u, 0.3)
    cut = started(full_model, SensorSuite.perfect(), thrust_time_constant=tau)
    for dt in (0.1, 0.05, 0.15):
        cut.predict(u, dt)
    exact = u * (1.0 - math.exp(-0.3 / tau))
    assert one.thrust_actual_ is not None and cut.thrust_actual_ is not None
    np.testing.assert_allclose(one.thrust_actual_, exact, rtol=1e-12)
    np.testing.assert_allclose(cut.thrust_actual_, exact, rtol=1e-12)
    plain = started(full_model, SensorSuite.perfect())
    assert plain.thrust_actual_ is None
    with pytest.raises(InputError) as err:
        started(full_model, SensorSuite.perfect(), thrust_time_constant=0.0)
    assert err.value.argument == "thrust_time_constant"


def test_the_lagged_filter_predicts_a_lagged_plant(full_model: VehicleModel) -> None:
    """On a plant whose thrusters lag 0.1 s (and nothing else unlike the model), the filter
    told the lag predicts 2 s of changing thrusts (no samples) within a hundredth of the
    error of the filter that takes the thrust at once."""
    from uv_casadi.closedloop import Plant

    plant = Plant(full_model.params, time_constant=0.1, disturbance=(0.0,) * 6, dt=0.01)
    plant.reset(np.zeros(12), seed=0)
    filters = {
        lag: started(full_model, SensorSuite.perfect(), thrust_time_constant=lag)
        for lag in (None, 0.1)
    }
    rng = np.random.default_rng(5)
    for _ in range(20):  # a new command every 0.1 s
        u = rng.uniform(-10.0, 10.0, 4)
        plant.advance(u, 10)
        for ekf in filters.values():
            ekf.predict(u, 0.1)
    truth = plant.truth
    miss = {lag: np.abs(ekf.estimate[6:12] - truth[6:12]).max() for lag, ekf in filters.items()}
    assert miss[None] > 1e-3  # the lag matters here
    assert miss[0.1] < 0.01 * miss[None]


def test_lag_prediction_jacobian_is_exact(full_model: VehicleModel) -> None:
    """``ekf_predict_lag``'s F against central differences, the delivered thrusts and log T
    included; its current and log T are held."""
    fn = make_lag_prediction(full_model, 2)
    assert fn.name() == "ekf_predict_lag" and not fn.has_free()
    numbers = full_model.with_kinematics("euler").numbers
    s = np.concatenate([STATE, [0.1, -0.2], [1.0, 2.0, -1.0, 0.5], [math.log(0.08)]])
    nxt, jac = fn(s, THRUST, 0.05, numbers)
    np.testing.assert_array_equal(np.asarray(nxt).ravel()[[12, 13, 18]], s[[12, 13, 18]])
    np.testing.assert_allclose(np.asarray(jac), _central_jacobian(fn, s, 0.05, numbers),
                               rtol=JACOBIAN_RTOL, atol=JACOBIAN_ATOL)  # fmt: skip


def test_the_estimated_lag_predicts_as_the_known_one(full_model: VehicleModel) -> None:
    """Two paths to one prediction: the filter estimating the lag, at its prior T, predicts
    (no samples) what the filter told T predicts, the mean thrust per step symbolic in the
    one and numeric in the other."""
    known = started(full_model, SensorSuite.perfect(), thrust_time_constant=0.1)
    learns = started(full_model, SensorSuite.perfect(), thrust_time_constant=0.1,
                     estimate_thrust_lag=True)  # fmt: skip
    assert learns.state_.size == 14 + 4 + 1 and learns.state_names == known.state_names
    rng = np.random.default_rng(3)
    for _ in range(10):
        u = rng.uniform(-10.0, 10.0, 4)
        known.predict(u, 0.1)
        learns.predict(u, 0.1)
    np.testing.assert_allclose(learns.estimate, known.estimate, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(learns.thrust_actual_, known.thrust_actual_, rtol=1e-9)  # type: ignore[arg-type]
    assert learns.thrust_time_constant_ == pytest.approx(0.1, rel=1e-12)  # no sample, no change


def test_the_filter_learns_the_thrusters_lag_from_the_samples(full_model: VehicleModel) -> None:
    """A plant unlike the model only in its thrusters' 0.1 s lag, random thrust steps every
    0.1 s for 10 s, perfect sensors: from the prior median 0.05 s (DEFAULT_THRUST_LAG_PRIOR,
    log-std 1) the filter's time constant ends within 5 % of 0.1 s (0.0966 s: its steps of
    0.05 s hold the thrust's exact mean, not its course within the step, which the exact
    positions see; with the process noise 1e-4 it ends at 0.0986 s), and the run
    records it."""
    from uv_casadi.closedloop import DEFAULT_THRUST_LAG_PRIOR, Plant, run_closed_loop

    assert DEFAULT_THRUST_LAG_PRIOR == 0.05
    plant = Plant(full_model.params, time_constant=0.1, disturbance=(0.0,) * 6, dt=0.01)
    ekf = ExtendedKalmanFilter(full_model, estimate_thrust_lag=True)
    profile = np.random.default_rng(4).uniform(-8.0, 8.0, (100, 4))
    res = run_closed_loop(plant, "perfect", ekf, profile, 10.0, period=0.1, seed=4)
    tau = ekf.thrust_time_constant_
    assert tau is not None and abs(tau - 0.1) < 0.005
    assert res.estimate.shape[1] == 14  # the 12-vector and the current: the lag is the filter's
    assert res.meta["estimator"]["thrust_time_constant_estimate"] == pytest.approx(tau)
