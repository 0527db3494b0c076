"""simulate_batch: many vehicles, states and thrusts in one call, each its own simulate()."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import EulerSingularityError, InputError, VehicleParams, build_model, simulate
from uv_casadi.model import parameter_layout
from uv_casadi.simulation import PAPER_CASES, simulate_batch

SAME = 1e-12


def vehicles(n: int, seed: int) -> list[VehicleParams]:
    rng = np.random.default_rng(seed)
    base = VehicleParams()
    am = base.added_mass_diagonal
    return [
        base.replace(cd_axial=float(rng.normal(0.3, 0.03)),
                     added_mass=tuple(float(a) for a in am * rng.uniform(0.9, 1.1, 6)))
        for _ in range(n)
    ]  # fmt: skip


@pytest.mark.parametrize("compiled", [True, False])
def test_each_case_equals_its_own_simulate(compiled: bool) -> None:
    model = build_model(terms="full")
    params = vehicles(6, 1)
    rng = np.random.default_rng(2)
    thrust = rng.uniform(5, 30, size=(6, 4))
    x0 = np.zeros((6, 12))
    x0[:, 6] = rng.uniform(0, 1, 6)
    batch = simulate_batch(model, thrust, x0=x0, params=params, t_final=3.0, dt=0.01,
                           compiled=compiled)  # fmt: skip
    assert (
        batch.state.shape == (6, 301, 12) and batch.thrust.shape == (6, 301, 4) and len(batch) == 6
    )
    assert batch.status == ("ok",) * 6
    for i in range(6):
        own = simulate(build_model(params[i], terms="full"), thrust[i], t_final=3.0, dt=0.01,
                       x0=x0[i], compiled=compiled)  # fmt: skip
        np.testing.assert_allclose(batch.state[i], own.state, rtol=SAME, atol=SAME)
        np.testing.assert_array_equal(batch.thrust[i], own.thrust)
        np.testing.assert_array_equal(batch.case(i).state, batch.state[i])
    np.testing.assert_array_equal(batch.p, np.array([v.to_vector() for v in params]))


def test_profiles_and_broadcasting() -> None:
    model = build_model(terms="restoring")
    profiles = np.random.default_rng(3).uniform(0, 20, size=(3, 200, 4))
    batch = simulate_batch(model, profiles, dt=0.01)  # one vehicle, one x0, three profiles
    for i in range(3):
        own = simulate(model, profiles[i], dt=0.01)
        np.testing.assert_array_equal(batch.state[i], own.state)
    p_rows = np.array([v.to_vector() for v in vehicles(4, 5)])
    one_thrust = simulate_batch(model, PAPER_CASES["case2"], params=p_rows, t_final=1.0)
    assert len(one_thrust) == 4 and np.all(one_thrust.thrust == np.array(PAPER_CASES["case2"]))


def test_a_failing_case_is_marked_and_the_others_go_on() -> None:
    model = build_model(terms="ideal", kinematics="euler")
    thrust = np.array([PAPER_CASES["case1"], PAPER_CASES["case3"], [10, 10, 11.8, 11.8]])
    batch = simulate_batch(model, thrust, t_final=8.0, dt=0.01)
    # cases 1 and 3 loop through theta = 90 deg: the Euler form refuses there
    assert batch.status[0] == batch.status[1] == "euler_singularity" and batch.status[2] == "ok"
    for i in (0, 1):
        with pytest.raises(EulerSingularityError) as info:
            simulate(model, thrust[i], t_final=8.0, dt=0.01)
        assert batch.failure_time[i] == pytest.approx(info.value.time, rel=0, abs=1e-12)
        assert np.isnan(batch.state[i, -1]).all() and "theta" in batch.reason[i]
    assert np.isnan(batch.failure_time[2]) and batch.ok.tolist() == [False, False, True]
    assert len(batch.case(0)) == round(batch.failure_time[0] / 0.01)


def test_summary_and_xarray() -> None:
    model = build_model(terms="full")
    batch = simulate_batch(model, PAPER_CASES["case2"], params=vehicles(3, 7), t_final=2.0)
    frame = batch.summary()
    assert list(frame["status"]) == ["ok"] * 3
    np.testing.assert_array_equal(frame["x"].to_numpy(), batch.state[:, -1, 0])
    speed = np.linalg.norm(batch.state[:, -1, 6:9], axis=1)
    np.testing.assert_allclose(frame["speed"].to_numpy(), speed, rtol=SAME, atol=0)
    ds = batch.to_xarray()
    assert ds.sizes["case"] == 3 and ds.sizes["time"] == 201
    np.testing.assert_array_equal(ds["theta"].to_numpy(), batch.state[:, :, 4])


def test_bad_batches_are_named() -> None:
    model = build_model(terms="full")
    with pytest.raises(InputError) as info:
        simulate_batch(model, np.ones((3, 4)), x0=np.zeros((2, 12)), t_final=1.0)
    assert info.value.argument in ("x0", "thrust") and "1 or B" in info.value.detail
    with pytest.raises(InputError) as info:
        simulate_batch(model, np.ones(4), params=np.ones((2, 3)), t_final=1.0)
    assert info.value.argument == "params" and str(parameter_layout(4).size) in info.value.detail
    with pytest.raises(InputError, match="centre of gravity"):
        simulate_batch(model, np.ones(4), params=[VehicleParams(r_g=(0, 0, 0.01))], t_final=1.0)
    with pytest.raises(InputError) as info:
        simulate_batch(model, np.ones(4), t_final=1e9)
    assert info.value.argument == "t_final"
