"""The planner's options: validated once, named in every error, frozen and hashable."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from uv_casadi import InputError, VehicleParams
from uv_casadi.ocp import PlanOptions


def test_defaults_and_conversions() -> None:
    loose: dict[str, Any] = {
        "thrust_min": -20, "thrust_max": [10, 20, 30, 40], "waypoints": [0.25, 0.75],
        "depth_window": [-1, 2], "end_velocity": None, "solver_options": None,
    }  # fmt: skip
    options = PlanOptions(**loose)
    assert options.intervals == 100 and options.substeps == 4 and options.solver == "ipopt"
    assert options.thrust_min == -20.0 and isinstance(options.thrust_min, float)
    assert options.thrust_max == (10.0, 20.0, 30.0, 40.0)
    assert options.waypoints == (0.25, 0.75) and options.waypoint_stages == (25, 75)
    assert options.depth_window == (-1.0, 2.0)
    assert options.end_velocity == (0.0,) * 6 and options.solver_options == {}
    assert options.newton and not PlanOptions(free_time=True, time_weight=1.0).newton


def test_frozen_and_hashable_by_value() -> None:
    """plan() keys its planners by the options: equal values, equal keys."""
    a = PlanOptions(intervals=40, thrust_max=40, solver_options={"ipopt.max_iter": 50})
    b = PlanOptions(intervals=40, thrust_max=40.0, solver_options={"ipopt.max_iter": 50})
    assert a == b and hash(a) == hash(b)
    assert a != PlanOptions(intervals=40, solver_options={"ipopt.max_iter": 51})
    assert a != PlanOptions(intervals=41)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.intervals = 50  # type: ignore[misc]


BAD: list[tuple[dict[str, Any], str, str]] = [
    ({"intervals": 1}, "intervals", "intervals must be an integer of at least 2, got 1"),
    ({"intervals": 10.0}, "intervals", "must be an integer"),
    ({"substeps": 0}, "substeps", "substeps must be an integer of at least 1, got 0"),
    ({"objective": "fast"}, "objective", "objective must be one of energy, time, got 'fast'"),
    ({"objective": "time"}, "objective", "objective 'time' needs free_time=True"),
    ({"solver": "snopt"}, "solver", "solver must be one of ipopt, fatrop, got 'snopt'"),
    ({"compiled": "yes"}, "compiled", r"compiled must be a bool \(True or False\), got str"),
    ({"free_time": 1}, "free_time", "free_time must be a bool"),
    ({"t_final": -1.0}, "t_final", r"t_final must be a positive finite number \(s\), got -1"),
    ({"t_bounds": (5.0, 1.0)}, "t_bounds", r"t_bounds must satisfy 0 < min < max"),
    ({"free_time": True}, "time_weight", "time_weight must be positive with free time"),
    ({"thrust_min": "low"}, "thrust_min", "thrust_min must be a finite number"),
    ({"thrust_min": 10, "thrust_max": 5}, "thrust_min", "thrust_min must not exceed thrust_max"),
    ({"thrust_max": [1, 2, np.nan]}, "thrust_max", "NaN or infinite"),
    ({"rate_max": 0.0}, "rate_max", r"rate_max must be a positive finite number \(N/s\)"),
    ({"depth_window": (1.0, -1.0)}, "depth_window", "z_min < z_max"),
    ({"obstacles": -1}, "obstacles", "obstacles must be an integer of at least 0"),
    ({"clearance": -0.1}, "clearance", "clearance must be a non-negative"),
    ({"waypoints": [1.5]}, "waypoints", r"waypoints must be fractions of T in \(0, 1\)"),
    ({"waypoints": 0.5}, "waypoints", "waypoints must be a sequence"),
    ({"target_tolerance": (-1, 0)}, "target_tolerance", "non-negative"),
    ({"end_speed_tolerance": -1}, "end_speed_tolerance", "non-negative"),
    ({"end_velocity": [0, 0]}, "end_velocity", "end_velocity must be 6 finite numbers"),
    ({"solver_options": [("a", 1)]}, "solver_options", "solver_options must be a Mapping"),
    ({"solver": "fatrop", "rate_max": 5.0}, "solver", "fatrop.*fixed time and no rate_max"),
    ({"solver": "fatrop", "free_time": True, "objective": "time"}, "solver",
     "fatrop.*fixed time and no rate_max"),
]  # fmt: skip


@pytest.mark.parametrize(("kwargs", "argument", "message"), BAD)
def test_a_bad_option_is_named(kwargs: dict[str, Any], argument: str, message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        PlanOptions(**kwargs)
    assert info.value.argument == argument
    assert str(info.value) == f"{argument} {info.value.detail}"
    assert "--" not in str(info.value)  # Python arguments, never command-line flags


def test_waypoints_must_fall_on_their_own_inner_grid_points() -> None:
    for fractions in ([0.975], [0.01], [0.5, 0.51]):  # stage N, stage 0, one stage twice
        with pytest.raises(InputError, match="waypoints must each fall on its own grid point"):
            PlanOptions(intervals=20, waypoints=tuple(fractions))
    assert PlanOptions(intervals=20, waypoints=(0.05, 0.95)).waypoint_stages == (1, 19)


LIMITS: list[tuple[Callable[[], VehicleParams], Any, Any, list[float], list[float]]] = [
    (VehicleParams, -40.0, 40.0, [-40.0] * 4, [40.0] * 4),
    (lambda: VehicleParams(thrust_min=-3.5, thrust_max=3.5), -40.0, 40.0, [-3.5] * 4, [3.5] * 4),
    (lambda: VehicleParams(thrust_min=0.0), -40.0, (10, 20, 30, 40), [0.0] * 4, [10, 20, 30, 40]),
    (lambda: VehicleParams(thrust_max=(5, 50, 5, 50)), -2.0, 40.0, [-2.0] * 4, [5, 40, 5, 40]),
]  # fmt: skip


@pytest.mark.parametrize(("params", "lo", "hi", "want_lo", "want_hi"), LIMITS)
def test_thrust_limits_are_the_planners_within_the_vehicles(
    params: Callable[[], VehicleParams],
    lo: Any,
    hi: Any,
    want_lo: list[float],
    want_hi: list[float],
) -> None:
    got_lo, got_hi = PlanOptions(thrust_min=lo, thrust_max=hi).thrust_limits(params())
    np.testing.assert_array_equal(got_lo, want_lo)
    np.testing.assert_array_equal(got_hi, want_hi)


def test_thrust_limits_that_do_not_fit_the_vehicle() -> None:
    with pytest.raises(InputError, match=r"thrust_max must be 1 or 4 numbers.*got 3") as info:
        PlanOptions(thrust_max=(1, 2, 3)).thrust_limits(VehicleParams())
    assert info.value.argument == "thrust_max"
    with pytest.raises(InputError, match="leave no thrust within the vehicle's own limits"):
        PlanOptions(thrust_min=5.0).thrust_limits(VehicleParams(thrust_max=3.5))
    with pytest.raises(InputError, match="thrust_min must not exceed thrust_max"):
        PlanOptions(thrust_min=(0, 0, 0, 50)).thrust_limits(VehicleParams())


def test_a_plan_too_big_is_refused_naming_its_larger_factor(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """intervals x substeps RK4 steps: beyond MAX_RK4_STEPS (or this machine's memory), an
    InputError before anything is built, naming intervals or substeps, whichever is larger."""
    from uv_casadi.ocp import options as module

    monkeypatch.setattr("uv_casadi.validation.available_memory", lambda: 2**40)
    assert PlanOptions(intervals=25_000).intervals == 25_000  # 100000 steps: the most
    with pytest.raises(InputError) as err:
        PlanOptions(intervals=25_001)
    assert err.value.argument == "intervals" and str(module.MAX_RK4_STEPS) in err.value.detail
    with pytest.raises(InputError) as err:
        PlanOptions(intervals=10, substeps=10_001)
    assert err.value.argument == "substeps"
    monkeypatch.setattr("uv_casadi.validation.available_memory", lambda: 2**30)
    with pytest.raises(InputError) as err:
        PlanOptions(intervals=10_000)  # 40000 steps, about 1.7 GB: more than half of 1 GiB
    assert err.value.argument == "intervals" and "available" in err.value.detail
    assert PlanOptions(intervals=1_000).intervals == 1_000  # about 0.26 GB
