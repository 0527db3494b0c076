"""The vehicle: its numbers, parameter files, hydrodynamics, kinematics, the symbolic model."""

from __future__ import annotations

from .paramfile import load_params, params_from_toml, params_to_toml
from .params import ThrusterLayout, VehicleParams, paper_thruster_layout
from .vehicle import (
    EULER_STATE_NAMES,
    KINEMATICS,
    PRESETS,
    QUATERNION_STATE_NAMES,
    TERMS,
    VehicleModel,
    build_model,
    coriolis_matrix,
    damping_vector,
    resolve_terms,
    restoring_vector,
)

__all__ = [
    "EULER_STATE_NAMES",
    "KINEMATICS",
    "PRESETS",
    "QUATERNION_STATE_NAMES",
    "TERMS",
    "ThrusterLayout",
    "VehicleModel",
    "VehicleParams",
    "build_model",
    "coriolis_matrix",
    "damping_vector",
    "load_params",
    "paper_thruster_layout",
    "params_from_toml",
    "params_to_toml",
    "resolve_terms",
    "restoring_vector",
]
