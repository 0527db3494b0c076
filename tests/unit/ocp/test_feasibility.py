"""Refusals before solving: what can never be done is refused in words, with the numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import VehicleModel, VehicleParams, build_model
from uv_casadi.ocp import InfeasibleRequestError, PlanOptions, PlanProblem, PlanRequest, plan
from uv_casadi.ocp.feasibility import check_request, one_way_reason, reach

from .ocp_checks import TARGET, D


def test_impossible_requests_are_refused_in_words(ideal: VehicleModel, full: VehicleModel) -> None:
    with pytest.raises(InfeasibleRequestError, match="surge speed can only grow"):
        plan(ideal, [5, 0, 0, 0, 0, 0], thrust_min=0.0, intervals=20)
    with pytest.raises(InfeasibleRequestError, match="surge speed can only grow"):
        plan(ideal, [0, 0, 0, 0, 0, D(90)], thrust_min=0.0, intervals=20)  # even to turn
    with pytest.raises(InfeasibleRequestError, match=r"at most 0\.5 m"):
        plan(ideal, [5, 0, 0, 0, 0, 0], thrust_min=0.0, end_speed_tolerance=0.05,
             t_final=10.0, intervals=20)  # fmt: skip
    with pytest.raises(InfeasibleRequestError, match="too far"):
        plan(full, [500, 0, 0, 0, 0, 0], t_final=10.0, intervals=20)
    with pytest.raises(InfeasibleRequestError, match="depth window"):
        plan(ideal, [5, 0, 3, 0, 0, 0], depth_window=(-1.0, 1.0), intervals=20)
    with pytest.raises(InfeasibleRequestError, match="obstacle 1"):
        plan(ideal, [5, 0, 0, 0, 0, 0], obstacles=[[5, 0, 0, 1.0]], intervals=20)
    with pytest.raises(InfeasibleRequestError, match="waypoint 1 lies within obstacle 1"):
        plan(ideal, [8, 0, 0, 0, 0, 0], obstacles=[[4, 0, 0, 1.0]], waypoints=[[4, 0.5, 0]],
             waypoint_times=[0.5], intervals=20)  # fmt: skip
    with pytest.raises(InfeasibleRequestError, match="waypoint 1 depth"):
        plan(ideal, [8, 0, 0, 0, 0, 0], waypoints=[[4, 0, 5]], waypoint_times=[0.5],
             depth_window=(-1.0, 1.0), intervals=20)  # fmt: skip
    with pytest.raises(InfeasibleRequestError, match="pitch targets beyond 85 deg"):
        plan(ideal, [5, 0, 0, 0, D(86), 0], intervals=20)


def test_the_reach_uses_the_limits_the_plan_keeps(restoring: VehicleModel) -> None:
    """F / m T^2 / 4 with F the total of the intersected limits: the vehicle's 2 N, not the
    planner's default 40 N."""
    limited = build_model(VehicleParams(thrust_min=-2.0, thrust_max=2.0), terms="restoring")
    options = PlanOptions(intervals=20, t_final=12.0)
    assert reach(PlanProblem(limited, options), 12.0) == pytest.approx(8.0 / 28.6 * 144 / 4)
    assert reach(PlanProblem(restoring, options), 12.0) == pytest.approx(160.0 / 28.6 * 144 / 4)
    request = PlanRequest.create(options, TARGET)
    check_request(PlanProblem(restoring, options), request)  # 11.4 m is within 201 m
    with pytest.raises(InfeasibleRequestError) as info:
        check_request(PlanProblem(limited, options), request)
    distance = math.dist(TARGET[:3], [0, 0, 0])
    assert info.value.reason.startswith(f"too far for the thrust: {distance:.3g} m")
    # a moving start has no quick bound: the solver decides
    moving = PlanRequest.create(options, TARGET, x0=np.r_[np.zeros(6), 0.5, np.zeros(5)])
    check_request(PlanProblem(limited, options), moving)


def test_the_one_way_reason_has_the_vehicles_numbers(
    full: VehicleModel, ideal: VehicleModel
) -> None:
    one_way = PlanOptions(thrust_min=0.0, end_speed_tolerance=0.25)
    text = one_way_reason(PlanProblem(full, one_way))
    assert "nothing but drag" in text and "coasting from 1 m/s down to 0.25 m/s takes 8.5 m" in text
    assert "coasting" not in one_way_reason(PlanProblem(ideal, one_way))  # no drag to coast on
    assert one_way_reason(PlanProblem(full, PlanOptions())) == ""  # reversible thrust
