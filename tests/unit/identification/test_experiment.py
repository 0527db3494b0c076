"""Experiment records: validation, CSV reading, noise from a sensors file, synthetic runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uv_casadi import build_model, simulate
from uv_casadi.closedloop import Plant, SensorSuite, sensors_to_toml
from uv_casadi.errors import InputError
from uv_casadi.identification import (
    DEFAULT_NOISE,
    Experiment,
    channel_noise,
    read_experiment,
    record_experiment,
)


def test_noise_from_a_sensors_file_is_the_default_suites(tmp_path: Path) -> None:
    path = tmp_path / "sensors.toml"
    path.write_text(sensors_to_toml(SensorSuite.default()))
    noise = channel_noise(path)
    assert noise == pytest.approx(DEFAULT_NOISE)
    assert channel_noise(SensorSuite.perfect())["u"] == 1e-9  # zero noise floored


def test_the_packages_own_csv_round_trips(tmp_path: Path) -> None:
    traj = simulate(build_model(terms="full"), [5.0, 6.0, 6.0, 5.0], t_final=2.0, dt=0.1)
    path = traj.to_csv(tmp_path / "run.csv")
    run = read_experiment(path)
    assert run.channels == tuple(traj.names[1:13])
    assert run.n_samples == 21 and run.thrust.shape == (20, 4)
    assert np.allclose(run.measurements["u"], traj.state[:, 6])
    assert run.noise == {c: DEFAULT_NOISE[c] for c in run.channels}


def test_blank_cells_are_missing_samples(tmp_path: Path) -> None:
    path = tmp_path / "gaps.csv"
    path.write_text("t,u,f1,f2,f3,f4\n0,0.0,1,1,1,1\n0.1,,1,1,1,1\n0.2,0.2,1,1,1,1\n")
    run = read_experiment(path)
    assert np.isnan(run.measurements["u"][1]) and run.measurements["u"][2] == 0.2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"time": [0.0, 0.1, 0.3]}, "uniformly sampled"),
        ({"time": [0.0]}, "at least two samples"),
        ({"measurements": {"speed": [0, 0, 0]}}, "state channels"),
        ({"measurements": {"u": [np.nan] * 3}}, "no finite sample"),
        ({"noise": {"u": 0.0}}, "positive"),
        ({"thrust": np.ones((5, 4))}, "shape"),
    ],
)
def test_bad_experiments(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {
        "time": [0.0, 0.1, 0.2], "thrust": np.ones((2, 4)), "measurements": {"u": [0, 1, 2]},
        "name": "tank",
    }  # fmt: skip
    args.update(kwargs)
    with pytest.raises(InputError, match=match) as err:
        Experiment(**args)  # type: ignore[arg-type]
    assert "tank" in err.value.argument


def test_record_experiment_samples_the_plant_with_its_sensors() -> None:
    plant = Plant(disturbance=[0.0] * 6)
    run, truth = record_experiment(plant, [5.0, 6.0, 6.0, 5.0], 5.0, seed=1)
    assert run.n_samples == 51 and truth.shape == (51, 12)
    # the DVL at 5 Hz on a 10 Hz grid: every other sample, some lost; the depth at 10 Hz
    u = run.measurements["u"]
    assert np.all(np.isnan(u[1::2])) and np.isfinite(u[::2]).sum() >= 20
    resid = run.measurements["z"] - truth[:, 2]
    assert abs(np.std(resid) - 0.02) < 0.01
    assert run.noise["psi"] == pytest.approx(math.radians(1.0))
    with pytest.raises(InputError, match="whole number"):
        record_experiment(plant, [5.0] * 4, 5.05, seed=1)


def test_a_run_past_80_degrees_of_pitch_is_refused() -> None:
    from uv_casadi.identification import identify

    theta = np.linspace(0.0, math.radians(85.0), 11)
    run = Experiment(time=np.arange(11) * 0.1, thrust=np.ones((10, 4)),
                     measurements={"theta": theta}, name="loop")  # fmt: skip
    with pytest.raises(InputError, match="past 80 deg"):
        identify(build_model(terms="full"), [run], ["hydrodynamics.cd_axial"])
