"""The EKF estimating the vehicle's numbers as factors: the prediction, its Jacobian, learning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.closedloop import (
    ExtendedKalmanFilter,
    Plant,
    SensorSuite,
    make_lag_prediction,
    make_param_prediction,
    make_prediction,
    run_closed_loop,
)
from uv_casadi.control import mismatch_params
from uv_casadi.model.vector import parameter_layout

from .test_estimator import JACOBIAN_ATOL, JACOBIAN_RTOL, STATE, THRUST, _central_jacobian

FACTORS = {"hydrodynamics.added_mass": 1.15, "hydrostatics.r_b[2]": 0.8}
"""A vehicle unlike the model in two numbers: 15 % more added mass, the CB 20 % lower."""


def _scaled(model: VehicleModel, factors: dict[str, float]) -> VehicleModel:
    """The independent path: the model of a vehicle whose numbers are scaled so."""
    layout = parameter_layout(model.n_thrusters)
    p = np.array(model.p, dtype=float)
    for name, k in factors.items():
        p[layout.indices([name])] *= k
    return build_model(VehicleParams.from_vector(p, like=model.params), terms="full")


def _groups(model: VehicleModel, names: list[str]) -> tuple[tuple[int, ...], ...]:
    layout = model.parametric.layout
    return tuple(tuple(layout.indices([name])) for name in names)


def test_a_factor_predicts_as_the_vehicle_whose_number_it_scales(full_model: VehicleModel) -> None:
    """``ekf_predict_params`` at factors k steps as ``ekf_predict`` of the vehicle built with
    those numbers scaled by k (derived from p in the one, by build_model in the other); at
    k = 1 it is the model's own step; the factors are held."""
    names = list(FACTORS)
    fn = make_param_prediction(full_model, _groups(full_model, names), 2)
    assert fn.name() == "ekf_predict_params" and fn.name_in() == ["state", "thrust", "dt", "p"]
    p = np.array(full_model.p, dtype=float)
    s = np.concatenate([STATE, [0.1, -0.2]])
    plain = make_prediction(full_model, 2)
    for factors in ({name: 1.0 for name in names}, FACTORS):
        k = np.array([factors[name] for name in names])
        nxt = np.asarray(fn(np.concatenate([s, k]), THRUST, 0.05, p)[0]).ravel()
        other = _scaled(full_model, factors).with_kinematics("euler")
        ref = np.asarray(plain(s, THRUST, 0.05, other.numbers)[0]).ravel()
        np.testing.assert_allclose(nxt[:14], ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(nxt[14:], k)
    # and the factors move the step: the CB's height changes the restoring moment
    base = np.asarray(plain(s, THRUST, 0.05, full_model.with_kinematics("euler").numbers)[0])
    assert np.abs(nxt[:12] - base.ravel()[:12]).max() > 1e-5


@pytest.mark.parametrize("lag", [False, True])
def test_param_prediction_jacobian_is_exact(full_model: VehicleModel, lag: bool) -> None:
    """F against central differences, the factors' columns (through derive_numbers) and,
    learning the lag too, the delivered thrusts and log T included."""
    names = ["hydrodynamics.added_mass", "hydrostatics.r_b[2]", "thrusters.gain[1]"]
    fn = make_param_prediction(full_model, _groups(full_model, names), 2, lag=lag)
    assert fn.name() == ("ekf_predict_lag_params" if lag else "ekf_predict_params")
    extra = [1.0, 2.0, -1.0, 0.5, math.log(0.08)] if lag else []
    s = np.concatenate([STATE, [0.1, -0.2], extra, [1.1, 0.9, 1.03]])
    p = np.array(full_model.p, dtype=float)
    _, jac = fn(s, THRUST, 0.05, p)
    jac = np.asarray(jac)
    np.testing.assert_allclose(jac, _central_jacobian(fn, s, 0.05, p),
                               rtol=JACOBIAN_RTOL, atol=JACOBIAN_ATOL)  # fmt: skip
    assert np.abs(jac[6:12, -3:]).max() > 1e-4  # the factors reach the accelerations


def test_the_lag_and_the_factors_predict_as_the_lag_alone_at_factors_one(
    full_model: VehicleModel,
) -> None:
    """``ekf_predict_lag_params`` at k = 1 is ``ekf_predict_lag``: the same lagged thrust."""
    names = ["hydrodynamics.cl_body"]
    both = make_param_prediction(full_model, _groups(full_model, names), 2, lag=True)
    lag = make_lag_prediction(full_model, 2)
    s = np.concatenate([STATE, [0.1, -0.2], [1.0, 2.0, -1.0, 0.5], [math.log(0.08)]])
    a = np.asarray(both(np.concatenate([s, [1.0]]), THRUST, 0.05, full_model.p)[0]).ravel()
    b = np.asarray(lag(s, THRUST, 0.05, full_model.with_kinematics("euler").numbers)[0]).ravel()
    np.testing.assert_allclose(a[:19], b, rtol=1e-12, atol=1e-12)


def test_the_filter_learns_the_vehicle_s_numbers_and_its_lag(full_model: VehicleModel) -> None:
    """A plant with 15 % more added mass, its CB 20 % lower and a 0.1 s thrust lag, random
    thrust steps every 0.1 s for 20 s, perfect sensors: the filter that estimates the
    numbers of :func:`mismatch_params` and the lag ends with the added mass and CB factors
    within 3 % of the plant's and the lag within 5 %; the untouched numbers' factors stay
    within 3 % of 1; and the run's meta records them."""
    plant_model = _scaled(full_model, FACTORS)
    plant = Plant(plant_model.params, time_constant=0.1, disturbance=(0.0,) * 6, dt=0.01)
    ekf = ExtendedKalmanFilter(full_model, estimate_thrust_lag=True,
                               estimate_params=mismatch_params())  # fmt: skip
    profile = np.random.default_rng(5).uniform(-8.0, 8.0, (200, 4))
    res = run_closed_loop(plant, "perfect", ekf, profile, 20.0, period=0.1, seed=5)
    k = ekf.param_factors_
    assert k is not None and set(k) == set(mismatch_params())
    for name, truth in FACTORS.items():
        assert abs(k[name] - truth) < 0.03 * truth, (name, k[name])
    others = {name: v for name, v in k.items() if name not in FACTORS}
    assert max(abs(v - 1.0) for v in others.values()) < 0.03, others
    tau = ekf.thrust_time_constant_
    assert tau is not None and abs(tau - 0.1) < 0.005
    assert ekf.state_.size == 14 + 4 + 1 + len(k)
    assert res.estimate.shape[1] == 14
    assert res.meta["estimator"]["param_factors_estimate"] == pytest.approx(k)
    # the estimate as a vehicle: its added mass is the plant's to the factor's error
    p = ekf.params_estimate_
    assert p is not None
    am = parameter_layout(4).entry("hydrodynamics.added_mass").slice
    np.testing.assert_allclose(p[am], np.asarray(full_model.p)[am] * k["hydrodynamics.added_mass"])


def test_without_samples_the_factors_and_their_spread_stay_the_prior(
    full_model: VehicleModel,
) -> None:
    """The factors are constants: a prediction moves neither their mean (1) nor their
    variance (the prior's sd squared)."""
    spec = {"hydrodynamics.cl_body": 0.3}
    ekf = ExtendedKalmanFilter(full_model, SensorSuite.perfect(), estimate_params=spec).start(0.0)
    for _ in range(5):
        ekf.predict(THRUST, 0.1)
    assert ekf.param_factors_ == {"hydrodynamics.cl_body": 1.0}
    assert ekf.std_[-1] == pytest.approx(0.3, rel=1e-12)
    assert ExtendedKalmanFilter(full_model, SensorSuite.perfect()).start(0.0).param_factors_ is None


@pytest.mark.parametrize(
    ("spec", "argument"),
    [
        ("hydrodynamics.added_mass", "estimate_params"),
        ({}, "estimate_params"),
        ({"hydrodynamics.nothing": 0.2}, "estimate_params"),
        ({"hydrodynamics.added_mass[9]": 0.2}, "estimate_params"),
        ({"environment.current": 0.2}, "estimate_params"),
        ({"thrusters.time_constant": 0.2}, "estimate_params"),
        ({"thrusters.directions[0][0]": 0.1}, "estimate_params"),  # the structure
        ({"thrusters.thrust_max": 0.1}, "estimate_params"),
        ({"rigid_body.r_g[0]": 0.2}, "estimate_params"),  # 0: no factor moves it
        ({"hydrodynamics.added_mass": 0.2, "hydrodynamics.added_mass[1]": 0.2}, "estimate_params"),
        ({"hydrodynamics.cl_body": -0.1}, "estimate_params['hydrodynamics.cl_body']"),
        ({"hydrodynamics.cl_body": float("nan")}, "estimate_params['hydrodynamics.cl_body']"),
    ],
)
def test_bad_estimate_params_are_named(
    full_model: VehicleModel, spec: object, argument: str
) -> None:
    ekf = ExtendedKalmanFilter(full_model, SensorSuite.default(), estimate_params=spec)  # type: ignore[arg-type]
    with pytest.raises(InputError) as err:
        ekf.start(0.0)
    assert err.value.argument == argument
    assert "estimate_params" in str(err.value)


def test_an_unknown_or_shared_name_is_said_as_such(full_model: VehicleModel) -> None:
    def message(spec: dict[str, float]) -> str:
        ekf = ExtendedKalmanFilter(full_model, SensorSuite.default(), estimate_params=spec)
        with pytest.raises(InputError) as err:
            ekf.start(0.0)
        return str(err.value)

    text = message({"hydrodynamics.nothing": 0.2})
    assert "'hydrodynamics.nothing', not a parameter" in text and "hydrodynamics.cd_axial" in text
    text = message({"hydrodynamics.added_mass": 0.2, "hydrodynamics.added_mass[1]": 0.2})
    assert "'hydrodynamics.added_mass[1]' and 'hydrodynamics.added_mass'" in text
    with pytest.raises(InputError) as err:
        make_param_prediction(full_model, ((62, 63), (63,)))
    assert err.value.argument == "groups"


def test_the_current_not_estimated_is_current0_s(full_model: VehicleModel) -> None:
    """The down current the filter does not estimate is ``current0``'s, in its prediction as in
    ``current_estimate`` (it was the model's own in the prediction): 1 s predicted with
    ``current0 = (0.1, 0, 0.3)`` lands where the model of a vehicle in that water does, with
    and without factors."""
    water = (0.1, 0.0, 0.3)
    other = build_model(full_model.params.replace(current=water), "full", "euler")
    from uv_casadi.simulation import make_step

    step = make_step(other)
    x = np.zeros(12)
    for _ in range(10):
        x = np.asarray(step(x, THRUST, 0.1)[0]).ravel()
    for spec in (None, {"hydrodynamics.cl_body": 0.2}):
        ekf = ExtendedKalmanFilter(full_model, SensorSuite.perfect(), current0=water,
                                   estimate_params=spec).start(0.0)  # fmt: skip
        np.testing.assert_array_equal(ekf.current_estimate, water)
        ekf.predict(THRUST, 1.0)
        np.testing.assert_allclose(ekf.estimate, x, rtol=1e-9, atol=1e-12)
