"""The closed loop's real side: a plant unlike the model, its sensors, and an estimator.

:mod:`~uv_casadi.closedloop.current` (the water's velocity: constant or a
seeded random walk) -> :mod:`~uv_casadi.closedloop.plant` (the true vehicle,
with its own numbers, thruster errors and disturbances) ->
:mod:`~uv_casadi.closedloop.sensors` (depth, AHRS, gyro, DVL, position fix;
each with its rate, noise and drop-outs; :mod:`~uv_casadi.closedloop.sensorfile`
reads and writes them as TOML) -> :mod:`~uv_casadi.closedloop.estimator` (an
EKF of the 12 states and the current on the controller's model) ->
:mod:`~uv_casadi.closedloop.run` (:func:`run_closed_loop` under any thrust
law) -> :mod:`~uv_casadi.closedloop.result`.  Start with::

    from uv_casadi import build_model
    from uv_casadi.closedloop import ExtendedKalmanFilter, Plant, run_closed_loop
    model = build_model(terms="full")                      # the controller's model
    plant = Plant(current=(0.2, -0.1, 0.0))                # the true vehicle
    result = run_closed_loop(plant, "default", ExtendedKalmanFilter(model),
                             [8.0, 8.0, 8.0, 8.0], t_final=30.0, seed=1)
    result.plot("estimate.png")
"""

from __future__ import annotations

from .current import OceanCurrent
from .estimator import (
    DEFAULT_CURRENT_NOISE,
    DEFAULT_INITIAL_STD,
    DEFAULT_PROCESS_NOISE,
    DEFAULT_THRUST_LAG_PRIOR,
    NOISE_FLOOR,
    ExtendedKalmanFilter,
    make_lag_prediction,
    make_model_error,
    make_param_prediction,
    make_prediction,
)
from .plant import DEFAULT_DISTURBANCE, Plant, PlantSegment
from .result import ClosedLoopResult
from .run import run_closed_loop
from .sensorfile import (
    load_sensors,
    resolve_sensors,
    sensors_from_dict,
    sensors_from_toml,
    sensors_to_toml,
)
from .sensors import (
    DEFAULT_SENSORS,
    SENSOR_KINDS,
    Measurement,
    MeasurementModel,
    Sensor,
    SensorSchedule,
    SensorSuite,
    measurement_model,
)

__all__ = [
    "DEFAULT_CURRENT_NOISE",
    "DEFAULT_DISTURBANCE",
    "DEFAULT_INITIAL_STD",
    "DEFAULT_PROCESS_NOISE",
    "DEFAULT_SENSORS",
    "DEFAULT_THRUST_LAG_PRIOR",
    "NOISE_FLOOR",
    "SENSOR_KINDS",
    "ClosedLoopResult",
    "ExtendedKalmanFilter",
    "Measurement",
    "MeasurementModel",
    "OceanCurrent",
    "Plant",
    "PlantSegment",
    "Sensor",
    "SensorSchedule",
    "SensorSuite",
    "load_sensors",
    "make_lag_prediction",
    "make_model_error",
    "make_param_prediction",
    "make_prediction",
    "measurement_model",
    "resolve_sensors",
    "run_closed_loop",
    "sensors_from_dict",
    "sensors_from_toml",
    "sensors_to_toml",
]
