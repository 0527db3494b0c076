"""The vehicle: its numbers, parameter files, hydrodynamics, kinematics, the symbolic model."""

from __future__ import annotations

from .numbers import ModelStructure
from .paramfile import load_params, params_from_toml, params_to_toml
from .params import ThrusterLayout, VehicleParams, paper_thruster_layout
from .vector import ParameterLayout, parameter_layout
from .vehicle import (
    EULER_STATE_NAMES,
    KINEMATICS,
    PRESETS,
    QUATERNION_STATE_NAMES,
    STRUCTURES,
    TERMS,
    ParametricModel,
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
    "STRUCTURES",
    "TERMS",
    "ModelStructure",
    "ParameterLayout",
    "ParametricModel",
    "ThrusterLayout",
    "VehicleModel",
    "VehicleParams",
    "build_model",
    "coriolis_matrix",
    "damping_vector",
    "load_params",
    "paper_thruster_layout",
    "parameter_layout",
    "params_from_toml",
    "params_to_toml",
    "resolve_terms",
    "restoring_vector",
]
