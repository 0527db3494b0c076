"""The plant: its own vehicle, thruster errors, current and disturbance; never the controller's."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from uv_casadi import (
    CompilerWarning,
    InputError,
    VehicleModel,
    VehicleParams,
    build_model,
    simulate,
)
from uv_casadi.closedloop import OceanCurrent, Plant
from uv_casadi.model import params_to_toml

SAME_RTOL, SAME_ATOL = 1e-9, 1e-10  # one RK4 step written twice: rounding apart
LAG_RTOL, LAG_ATOL = 1e-6, 1e-9  # RK4 at dt / tau = 0.05 on an exponential
PROBABILITY = 0.999

THRUST = np.array([6.0, 4.0, 5.0, 7.0])
X0 = np.array([0.0, 0.0, 2.0, 0.0, 0.05, 0.3, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0])
QUIET = (0.0,) * 6


def test_matches_simulate_of_its_own_vehicle_with_a_current() -> None:
    params = VehicleParams().replace(cd_axial=0.4)
    current = (0.2, -0.1, 0.0)
    plant = Plant(params, current=current, disturbance=QUIET, dt=0.02).reset(X0, seed=1)
    seg = plant.advance(THRUST, 50)
    ref = simulate(build_model(params, terms="full"), THRUST, t_final=1.0, dt=0.02, x0=X0,
                   current=current)  # fmt: skip
    np.testing.assert_allclose(seg.euler_states, ref.state, rtol=SAME_RTOL, atol=SAME_ATOL)
    np.testing.assert_array_equal(seg.current, np.tile(current, (51, 1)))
    assert plant.time_ == pytest.approx(1.0, rel=1e-12, abs=0)


def test_thrust_gain_and_offset_act_as_the_vehicle_s_own() -> None:
    gain, offset = (1.05, 0.95, 1.0, 1.02), (0.1, -0.2, 0.0, 0.3)
    plant = Plant(thrust_gain=gain, thrust_offset=offset, disturbance=QUIET, dt=0.02)
    seg = plant.reset(X0, seed=2).advance(THRUST, 25)
    model = build_model(VehicleParams(thrust_gain=gain, thrust_offset=offset), terms="full")
    ref = simulate(model, THRUST, t_final=0.5, dt=0.02, x0=X0)
    np.testing.assert_allclose(seg.euler_states, ref.state, rtol=SAME_RTOL, atol=SAME_ATOL)
    np.testing.assert_allclose(plant.actual_thrust(THRUST), np.array(gain) * THRUST + offset,
                               rtol=1e-12, atol=1e-12)  # fmt: skip


def test_saturation_and_lag() -> None:
    tau, dt = 0.4, 0.02
    plant = Plant(thrust_max=5.0, time_constant=tau, disturbance=QUIET, dt=dt).reset(X0, seed=3)
    assert plant.model_.n_states == 17  # 13 + the actual thrusts
    np.testing.assert_array_equal(plant.actual_thrust(THRUST), 0.0)  # at rest at the start
    n = round(tau / dt)
    plant.advance(THRUST, n)
    # first-order lag towards the saturated command: 1 - e^-1 of it after one time constant
    expected = np.minimum(THRUST, 5.0) * (1 - math.exp(-1.0))
    np.testing.assert_allclose(plant.actual_thrust(THRUST), expected, rtol=LAG_RTOL, atol=LAG_ATOL)


def test_disturbance_has_its_stated_intensity() -> None:
    """Without drag, restoring or Coriolis forces, nu is a random walk of the disturbance."""
    sigma = np.array([0.01, 0.02, 0.03, 0.004, 0.005, 0.006])
    dt, n = 0.02, 20000
    plant = Plant(terms="ideal", disturbance=sigma, dt=dt).reset(seed=4)
    seg = plant.advance(np.zeros(4), n)
    steps = np.diff(seg.euler_states[:, 6:12], axis=0)
    lo, hi = chi2.ppf([(1 - PROBABILITY) / 2, (1 + PROBABILITY) / 2], n)
    for j in range(6):
        assert lo < np.sum(steps[:, j] ** 2) / (sigma[j] ** 2 * dt) < hi


def test_reproducible_from_the_seed_whatever_the_pieces() -> None:
    current = OceanCurrent((0.1, 0.1, 0.0), walk=0.01)

    def run(seed: int, pieces: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        plant = Plant(current=current, dt=0.02).reset(X0, seed=seed)
        segs = [plant.advance(THRUST, n) for n in pieces]
        states = np.vstack([segs[0].euler_states[:1]] + [s.euler_states[1:] for s in segs])
        return states, plant.current_

    a, ca_ = run(5, (20,))
    b, cb = run(5, (5, 15))
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ca_, cb, rtol=1e-12, atol=1e-15)
    c, _ = run(6, (20,))
    assert not np.allclose(a, c)


def test_plant_and_controller_share_no_parameter_object(full_model: VehicleModel) -> None:
    params = full_model.params  # the controller's vehicle, used on purpose for the plant
    p_before = full_model.p.copy()
    gain = np.array([1.0, 1.0, 1.0, 1.0])
    plant = Plant(params, thrust_gain=gain).reset(seed=7)
    assert plant.model_ is not full_model and plant.model_.p is not full_model.p
    # change the plant: the controller's model does not move
    plant.params = params.replace(cd_axial=params.cd_axial * 1.2)
    plant.reset(seed=7)
    assert plant.model_.params.cd_axial == pytest.approx(1.2 * params.cd_axial, rel=1e-12)
    assert full_model.params.cd_axial == params.cd_axial
    np.testing.assert_array_equal(full_model.p, p_before)
    # change the user's array after the reset: the running plant keeps its own numbers
    gain[0] = 2.0
    assert plant.params_.thrust_gain == (1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        plant.model_.p[0] = 1.0  # read-only: nobody changes a model's numbers in place
    # and the controller's model is not the plant's: its numbers are its own
    assert full_model.with_params(params).params.cd_axial == params.cd_axial


def test_reads_a_parameter_file(tmp_path: Path) -> None:
    path = tmp_path / "vehicle.toml"
    path.write_text(params_to_toml(VehicleParams(mass=30.0)))
    plant = Plant(path).reset(seed=8)
    assert plant.model_.params.mass == 30.0


def test_interpreted_plant_matches_compiled() -> None:
    kwargs = {"current": (0.1, 0.2, 0.0), "dt": 0.05}
    a = Plant(compiled=True, **kwargs).reset(X0, seed=9).advance(THRUST, 10)  # type: ignore[arg-type]
    b = Plant(compiled=False, **kwargs).reset(X0, seed=9).advance(THRUST, 10)  # type: ignore[arg-type]
    np.testing.assert_allclose(a.euler_states, b.euler_states, rtol=SAME_RTOL, atol=SAME_ATOL)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"terms": "restoring", "current": (0.1, 0.0, 0.0)}, "current"),
        ({"current": (0.1, 0.0)}, "current"),
        ({"disturbance": (0.1, 0.1)}, "disturbance"),
        ({"disturbance": (-0.1,) * 6}, "disturbance"),
        ({"params": "no-such-file.toml"}, "path"),
        ({"params": 3}, "params"),
        ({"thrust_gain": (1.0, 1.0)}, "thrust_gain"),
        ({"time_constant": -1.0}, "time_constant"),
        ({"dt": 0.0}, "dt"),
        ({"terms": "turbulent"}, "terms"),
    ],
)
def test_bad_arguments_are_named_at_reset(kwargs: dict[str, object], argument: str) -> None:
    plant = Plant(**kwargs)  # type: ignore[arg-type]  # the constructor only stores
    with pytest.raises(InputError) as err:
        plant.reset(seed=0)
    assert err.value.argument == argument


def test_advance_checks_its_arguments() -> None:
    plant = Plant().reset(seed=0)
    with pytest.raises(InputError) as err:
        plant.advance([1.0, 2.0], 3)
    assert err.value.argument == "thrust"
    with pytest.raises(InputError) as err:
        plant.advance(THRUST, 0)
    assert err.value.argument == "n_steps"
    with pytest.raises(InputError) as err:
        Plant().reset(seed=-1)
    assert err.value.argument == "seed"


def test_without_a_compiler_the_plant_warns_and_runs(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))  # a cold cache
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    plant = Plant(current=(0.1, 0.0, 0.0), disturbance=QUIET, dt=0.05, compiled=True)
    with pytest.warns(CompilerWarning, match="no C compiler"):
        plant.reset(X0, seed=10)
    seg = plant.advance(THRUST, 4)
    ref = Plant(current=(0.1, 0.0, 0.0), disturbance=QUIET, dt=0.05, compiled=False)
    np.testing.assert_allclose(seg.euler_states, ref.reset(X0, seed=10).advance(THRUST, 4)
                               .euler_states, rtol=SAME_RTOL, atol=SAME_ATOL)  # fmt: skip
