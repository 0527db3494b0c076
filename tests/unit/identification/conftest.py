"""Shared runs of the identification tests: a "real" vehicle unlike the default, noisy sensors."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from uv_casadi import VehicleModel, VehicleParams, build_model
from uv_casadi.analysis.autopilot import design_autopilot
from uv_casadi.closedloop import Plant
from uv_casadi.identification import Experiment, record_experiment

SIX = [
    "hydrodynamics.cd_axial",
    "hydrodynamics.added_mass[0]",
    "hydrodynamics.added_mass[1]",
    "hydrodynamics.added_mass[5]",
    "hydrodynamics.cd_crossflow",
    "hydrodynamics.cl_body",
]
"""The six coefficients the identification tests and the identification page fit."""

SURGE_THRUST = (5.0, 5.0, 5.0 * 0.0975 / 0.0825, 5.0 * 0.0975 / 0.0825)
"""Equal pairs whose pitch and yaw moments cancel (the paper's layout): a surge-only run."""


def true_vehicle() -> VehicleParams:
    """Numbers 20-50 % off the defaults."""
    base = VehicleParams()
    added = base.added_mass_diagonal.copy()
    added[0] *= 1.4
    added[1] *= 0.75
    added[5] *= 1.3
    return base.replace(
        cd_axial=0.3 * 1.3, added_mass=tuple(added), cd_crossflow=1.1 * 0.7, cl_body=1.2 * 0.7
    )


def manoeuvre(
    model: VehicleModel, speed: float, heading_deg: float, depth: float
) -> Callable[..., Any]:
    """An autopilot flying heading steps every 10 s and a depth step at 15 s."""
    ap = design_autopilot(model, speed)

    def law(t: float, x: np.ndarray) -> np.ndarray:
        ap.heading = math.radians(heading_deg) if (t % 20.0) >= 10.0 else 0.0
        ap.depth = depth if t >= 15.0 else 0.0
        return ap(t, x)

    return law


@pytest.fixture(scope="session")
def full_model() -> VehicleModel:
    return build_model(terms="full")


@pytest.fixture(scope="session")
def manoeuvring_runs(full_model: VehicleModel) -> list[Experiment]:
    """Two 30 s autopilot runs of the true vehicle, default sensors, no disturbance."""
    plant = Plant(true_vehicle(), disturbance=[0.0] * 6)
    runs = []
    for k, (speed, heading, depth) in enumerate([(0.8, 30.0, 1.0), (1.4, -40.0, -1.0)]):
        run, _ = record_experiment(
            plant, manoeuvre(full_model, speed, heading, depth), 30.0, seed=10 + k, name=f"run{k}"
        )
        runs.append(run)
    return runs


@pytest.fixture(scope="session")
def surge_truth() -> tuple[np.ndarray, np.ndarray]:
    """The true states of a 10 s surge-only run of the true vehicle from rest (no noise)."""
    plant = Plant(true_vehicle(), disturbance=[0.0] * 6)
    run, truth = record_experiment(plant, SURGE_THRUST, 10.0, seed=0)
    return run.time, truth


def noisy(
    time: np.ndarray, truth: np.ndarray, rng: np.random.Generator, noise: dict[str, float]
) -> Experiment:
    """An experiment of the true states plus Gaussian noise of ``noise`` per channel."""
    from uv_casadi.identification import CHANNELS

    meas = {
        c: truth[:, CHANNELS.index(c)] + noise[c] * rng.standard_normal(truth.shape[0])
        for c in noise
    }
    thrust = np.tile(np.array(SURGE_THRUST), (time.size - 1, 1))
    return Experiment(time=time, thrust=thrust, measurements=meas, noise=noise)
