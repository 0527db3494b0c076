"""The planning problem: the Euler-angle model, the thrust limits, a vehicle it cannot plan."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.ocp import PlanOptions, PlanProblem


def test_an_unlimited_vehicle_plans_on_its_euler_twin(restoring: VehicleModel) -> None:
    problem = PlanProblem(restoring, PlanOptions())
    assert problem.euler_model is restoring.with_kinematics("euler")
    assert problem.dynamics_model is problem.euler_model
    np.testing.assert_array_equal(problem.thrust_min, [-40.0] * 4)
    assert problem.hull_clearance == pytest.approx(restoring.params.hull_radius + 0.2)
    assert problem.reversible
    with pytest.raises(ValueError, match="read-only"):
        problem.thrust_max[0] = 100.0


def test_a_limited_vehicle_plans_without_the_saturation_kink() -> None:
    """Within the limits the saturation is the identity: the dynamics agree there, and only
    there (outside, the vehicle's model saturates)."""
    model = build_model(VehicleParams(thrust_min=-3.5, thrust_max=3.5), terms="restoring")
    problem = PlanProblem(model, PlanOptions(thrust_min=0.0))
    np.testing.assert_array_equal(problem.thrust_min, [0.0] * 4)
    np.testing.assert_array_equal(problem.thrust_max, [3.5] * 4)
    assert not problem.reversible
    planned, euler = problem.dynamics_model, problem.euler_model
    assert planned is not euler and planned.terms == euler.terms
    state = np.r_[0.1, 0.2, 0.3, 0.1, -0.2, 0.3, 0.5, 0.1, 0.0, 0.05, 0.02, 0.01]
    inside, outside = np.array([1.0, -3.5, 3.5, 0.0]), np.array([10.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(planned.rhs(state, inside), euler.rhs(state, inside))
    assert not np.allclose(planned.rhs(state, outside), euler.rhs(state, outside))


def test_what_the_planner_cannot_take() -> None:
    lagging = build_model(VehicleParams(thruster_time_constant=0.2), terms="ideal")
    with pytest.raises(InputError, match="model must have no thruster lag") as info:
        PlanProblem(lagging, PlanOptions())
    assert info.value.argument == "model"
    with pytest.raises(InputError, match="model must be a VehicleModel"):
        PlanProblem("ideal", PlanOptions())  # type: ignore[arg-type]


def test_the_problem_for_the_vehicle_of_a_solve(
    restoring: VehicleModel, full: VehicleModel
) -> None:
    """Another vehicle of the structure: its numbers, its thrust limits, its hull; the same
    vehicle (as params, as p, or no change) is the problem itself; nothing is built."""
    problem = PlanProblem(restoring, PlanOptions(thrust_max=30.0))
    assert problem.for_vehicle() is problem
    assert problem.for_vehicle(restoring.params) is problem
    assert problem.for_vehicle(restoring.p.copy()) is problem
    other = VehicleParams(hull_radius=0.12, thrust_min=-10.0, thrust_max=(5.0, 5.0, 50.0, 50.0))
    for given in (other, other.to_vector()):
        vehicle = problem.for_vehicle(given)
        assert vehicle.model is restoring and vehicle.options is problem.options
        np.testing.assert_array_equal(vehicle.thrust_min, [-10.0] * 4)
        np.testing.assert_array_equal(vehicle.thrust_max, [5.0, 5.0, 30.0, 30.0])  # intersected
        np.testing.assert_array_equal(vehicle.p, other.to_vector())
        assert vehicle.hull_clearance == pytest.approx(0.12 + 0.2)
    assert vehicle.structure == problem.structure  # saturation is no structure to the planner
    # the current alone, on a model that has the term
    moving = PlanProblem(full, PlanOptions()).for_vehicle(current=[0.1, -0.2, 0.0])
    assert moving.params.current == (0.1, -0.2, 0.0) and moving.params.mass == full.params.mass
    index = full.parametric.layout.entry("environment.current").slice
    np.testing.assert_array_equal(moving.p[index], [0.1, -0.2, 0.0])
