"""Fixtures of the closed-loop tests: the controller's model and autopilot, built once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import VehicleModel, VehicleParams, build_model
from uv_casadi.analysis import Autopilot, design_autopilot

from .manoeuvres import Zigzag

CRUISE_SPEED = 1.0  # m/s


@pytest.fixture(scope="session")
def full_model() -> VehicleModel:
    """The controller's model: the paper's vehicle, every term, quaternion kinematics."""
    return build_model(VehicleParams(), terms="full")


@pytest.fixture(scope="session")
def pilot(full_model: VehicleModel) -> Autopilot:
    """The LQR autopilot at 1 m/s, designed on the controller's model."""
    return design_autopilot(full_model, CRUISE_SPEED)


@pytest.fixture()
def zigzag(pilot: Autopilot) -> Zigzag:
    """+-60 deg about north, legs of 7.5 s."""
    pilot.heading = 0.0
    pilot.depth = float(pilot.trim.state[2])
    return Zigzag(pilot, math.radians(60.0), 7.5)


@pytest.fixture()
def cruise(pilot: Autopilot) -> np.ndarray:
    """The trim cruise at 1 m/s heading north: the true start of the runs."""
    return np.array(pilot.trim.state, dtype=float)
