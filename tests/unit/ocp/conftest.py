"""Fixtures of the planner's tests: the models, built once per session."""

from __future__ import annotations

import pytest

from uv_casadi import VehicleModel, build_model


@pytest.fixture(scope="session")
def ideal(models: dict[tuple[str, str], VehicleModel]) -> VehicleModel:
    """The ideal vehicle (eq. 18), quaternion kinematics."""
    return models[("ideal", "quaternion")]


@pytest.fixture(scope="session")
def restoring(models: dict[tuple[str, str], VehicleModel]) -> VehicleModel:
    """The ideal vehicle with restoring forces (eq. 17 without D), quaternion kinematics."""
    return models[("restoring", "quaternion")]


@pytest.fixture(scope="session")
def full() -> VehicleModel:
    """Every term: added mass, Coriolis, damping, current (none by default), restoring."""
    return build_model(terms="full")
