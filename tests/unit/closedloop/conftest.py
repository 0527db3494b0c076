"""Fixtures of the closed-loop tests: the controller's model and autopilot, built once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import VehicleModel, VehicleParams, build_model
from uv_casadi.analysis import Autopilot, design_autopilot

CRUISE_SPEED = 1.0  # m/s


class Zigzag:
    """The autopilot flying a zig-zag: heading +-amplitude about north, switched every half period.

    A feedback law ``thrust(t, estimate)`` for :func:`run_closed_loop`; the
    turns make the current observable in both directions.
    """

    def __init__(self, pilot: Autopilot, amplitude: float, half_period: float) -> None:
        self.pilot = pilot
        self.amplitude = amplitude
        self.half_period = half_period

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        leg = int(t // self.half_period) % 2
        self.pilot.heading = self.amplitude if leg == 0 else -self.amplitude
        return self.pilot(t, state)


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
