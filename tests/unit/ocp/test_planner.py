"""The planner end to end: optimality, re-simulation, constraints, the start state, the cache."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.caching import BoundedCache
from uv_casadi.ocp import PLANNERS, InfeasibleRequestError, Planner, plan, planner_for
from uv_casadi.ocp import planner as planner_module

from .ocp_checks import ATT_TOL, POS_TOL, TARGET, D, geodesic, resimulate

SUITE = [
    (8, 0, 0, 0, 0, 0), (-8, 0, 0, 0, 0, 0), (0, 8, 0, 0, 0, 0), (0, -8, 0, 0, 0, 0),
    (0, 0, 5, 0, 0, 0), (0, 0, -5, 0, 0, 0), (6, 6, 0, 0, 0, D(45)), (6, -6, 2, 0, 0, D(-45)),
    (-6, 6, 0, 0, 0, D(90)), (-6, -6, -2, 0, 0, D(180)), (0, 0, 0, 0, 0, D(180)),
    (5, 0, 0, 0, 0, D(180)), (0, 5, 0, 0, 0, D(90)), (10, 5, 2, 0, 0, D(45)), (3, 3, 3, 0, 0, 0),
    (-3, 3, -3, 0, 0, D(-90)), (8, 2, -1, 0, 0, D(20)), (2, -8, 1, 0, 0, D(-120)),
    (0, 0, 3, 0, 0, D(90)), (-5, 0, 3, 0, 0, 0),
]  # fmt: skip
REFERENCE: dict[str, Any] = {"intervals": 100, "t_final": 20.0, "substeps": 1}
"""The issue's reference grid: 100 intervals of one RK4 step over 20 s."""


@pytest.fixture(scope="module")
def presets(
    ideal: VehicleModel, restoring: VehicleModel, full: VehicleModel
) -> dict[str, VehicleModel]:
    return {"ideal": ideal, "restoring": restoring, "full": full}


def test_reference_manoeuvre_cost(restoring: VehicleModel) -> None:
    """The issue's reference: restoring, to (10, 5, 2) m, yaw 45 deg, 20 s, 100 intervals."""
    result = plan(restoring, TARGET, **REFERENCE)
    assert result.success and result.status == "Solve_Succeeded" and result.method == "ipopt"
    assert result.cost == pytest.approx(258.94, abs=0.01)
    assert result.max_violation < 1e-8


@pytest.mark.parametrize(
    ("preset", "intervals", "substeps"), [("ideal", 50, 2), ("restoring", 50, 2), ("full", 100, 4)]
)
def test_plan_re_simulates_to_the_target(
    presets: dict[str, VehicleModel], preset: str, intervals: int, substeps: int
) -> None:
    """The full model is unstable in cruise (Munk moment): an open-loop re-simulation
    magnifies integration error, so its plan uses RK4 steps of 0.05 s."""
    model = presets[preset]
    target = np.array(TARGET)
    planner = Planner(model, intervals=intervals, t_final=20.0, substeps=substeps)
    result = planner.solve(target)
    assert result.success, result.message
    end = resimulate(model, result).final_state
    assert np.linalg.norm(end[:3] - target[:3]) < POS_TOL
    assert geodesic(end[3:6], target[3:6]) < ATT_TOL
    assert np.max(np.abs(end[6:])) < 0.01
    pos_err, att_err = planner.resimulation_error(result)  # the same check, built in
    assert pos_err < POS_TOL and att_err < ATT_TOL


def test_coarse_plan_of_the_unstable_hull_is_flagged(full: VehicleModel) -> None:
    planner = Planner(full, intervals=20, t_final=20.0, substeps=1)
    result = planner.solve(TARGET)
    assert result.success
    pos_err, att_err = planner.resimulation_error(result)
    assert pos_err > 0.05 or att_err > D(5)  # converged, but not a real plan: raise substeps


@pytest.mark.parametrize("preset", ["ideal", "restoring"])
def test_energy_optimal_surge_is_the_double_integrator_optimum(
    presets: dict[str, VehicleModel], preset: str
) -> None:
    model = presets[preset]
    dist, t_end, n = 6.0, 20.0, 100
    result = plan(model, [dist, 0, 0, 0, 0, 0], intervals=n, t_final=t_end, substeps=1)
    assert result.success
    traj = result.trajectory
    total = traj.thrust[:-1].sum(axis=1)
    t_mid = traj.t[:-1] + t_end / n / 2
    analytic = 6 * model.params.mass * dist / t_end**2 * (1 - 2 * t_mid / t_end)
    np.testing.assert_allclose(total, analytic, rtol=1e-3, atol=1e-3 * np.abs(analytic).max())


@pytest.mark.parametrize("preset", ["ideal", "restoring", "full"])
def test_suite_of_targets_all_converge_with_reversible_thrust(
    presets: dict[str, VehicleModel], preset: str
) -> None:
    planner = Planner(presets[preset], intervals=40, t_final=20.0, substeps=2)
    failures = []
    for target in SUITE:
        result = planner.solve(target)
        if not result.success:
            failures.append((target, result.status))
    assert failures == []


ONE_WAY_AHEAD = [
    (8, 0, 0, 0, 0, 0), (15, 3, 0, 0, 0, D(20)), (20, 0, 2, 0, 0, 0), (20, -4, -1, 0, 0, D(-20)),
]  # fmt: skip
ONE_WAY_OTHERS = [
    (-8, 0, 0, 0, 0, 0), (0, 8, 0, 0, 0, 0), (6, 6, 0, 0, 0, D(45)), (8, 0, 2, 0, 0, 0),
    (0, 0, 0, 0, 0, D(180)),
]  # fmt: skip


LOCAL_FAILURES = ("Infeasible_Problem_Detected", "Error_In_Step_Computation", "Restoration_Failed")


def test_one_way_thrust_on_the_full_model(full: VehicleModel) -> None:
    """0..40 N: only drag slows the vehicle, so the end speed has a tolerance and the horizon
    is long.  Targets ahead (with room to coast) succeed; behind, to the side, a depth change
    close ahead, a heading reversal on the spot either succeed or fail with the one-way
    reason: IPOPT's verdict there is local (its restoration phase declares the problem
    infeasible, or fails in a step), and which one it gives moves with the last bits of the
    model's arithmetic."""
    planner = Planner(full, intervals=30, t_final=60.0, substeps=2, thrust_min=0.0,
                      thrust_max=40.0, end_speed_tolerance=0.25,
                      target_tolerance=(0.05, D(2)))  # fmt: skip
    outcomes = []
    for target in ONE_WAY_AHEAD + ONE_WAY_OTHERS:
        result = planner.solve(target)
        outcomes.append((target, result.status))
        if result.success:
            end = result.trajectory.state[-1]
            assert np.min(result.trajectory.thrust) >= -1e-8
            assert np.max(np.abs(end[6:])) <= 0.25 + 1e-6
            assert np.linalg.norm(end[:3] - np.array(target[:3])) <= 0.05 * np.sqrt(3) + 1e-6
        else:
            assert target in ONE_WAY_OTHERS, f"a target ahead failed: {target}: {result.message}"
            assert result.status in LOCAL_FAILURES, result.message
            assert "one-way thrust" in result.message and "nothing but drag" in result.message
            assert "coasting from 1 m/s down to 0.25 m/s takes 8.5 m" in result.message
    succeeded = [t for t, status in outcomes if status == "Solve_Succeeded"]
    assert len(succeeded) >= len(ONE_WAY_AHEAD) + 2


def test_constraints_hold_on_the_grid_and_between(restoring: VehicleModel) -> None:
    obstacle = np.array([5.0, 0.3, 0.2, 1.0])
    planner = Planner(restoring, intervals=60, t_final=20.0, substeps=2, thrust_min=-20,
                      thrust_max=20, rate_max=5.0, depth_window=(-0.5, 0.5), obstacles=1,
                      clearance=0.2)  # fmt: skip
    result = planner.solve([10, 0, 0, 0, 0, 0], obstacles=[obstacle])
    assert result.success, result.message
    traj = result.trajectory
    h = traj.t[1] - traj.t[0]
    u = traj.thrust[:-1]
    assert u.min() >= -20 - 1e-9 and u.max() <= 20 + 1e-9
    assert np.max(np.abs(np.diff(u, axis=0))) <= 5.0 * h + 1e-9
    assert traj["z"].min() >= -0.5 - 1e-9 and traj["z"].max() <= 0.5 + 1e-9
    hull = restoring.params.hull_radius
    d_grid = np.linalg.norm(traj.position - obstacle[:3], axis=1)
    assert d_grid.min() >= obstacle[3] + hull + 0.2 - 1e-6
    # between grid points, on a 10x finer re-simulation: within the stated margins
    fine = resimulate(restoring, result)
    d_fine = np.linalg.norm(fine.position - obstacle[:3], axis=1)
    assert d_fine.min() >= obstacle[3] + hull  # the 0.2 m clearance absorbs the gaps
    assert fine["z"].min() >= -0.5 - 0.02 and fine["z"].max() <= 0.5 + 0.02


def test_waypoints_and_free_time(ideal: VehicleModel) -> None:
    result = plan(ideal, [8, 0, 0, 0, 0, 0], waypoints=[[4, 2, 0]], waypoint_times=[0.5],
                  intervals=40, t_final=20.0, substeps=2)  # fmt: skip
    assert result.success
    np.testing.assert_allclose(result.trajectory.position[20], [4, 2, 0], atol=1e-8)
    fastest = plan(ideal, [8, 0, 0, 0, 0, 0], intervals=40, free_time=True, objective="time",
                   t_final=10.0, substeps=2)  # fmt: skip
    assert fastest.success
    bang_bang = np.sqrt(4 * 8.0 * ideal.params.mass / 160.0)  # all thrust at 40 N, no rotation
    assert bang_bang <= fastest.t_final < 1.15 * bang_bang
    assert np.max(np.abs(fastest.trajectory.thrust)) == pytest.approx(40.0, abs=1e-4)


def test_one_build_for_many_targets_and_warm_start(restoring: VehicleModel) -> None:
    """plan() keeps its planner in PLANNERS: the second target is solved by the same
    planner, on the same NLP solver, with no new entry."""
    first = plan(restoring, TARGET, **REFERENCE)
    held = planner_for(restoring, **REFERENCE)
    assert held.built  # the planner plan() used, with its solver
    solver, entries = held.nlp_solver, len(PLANNERS)
    second = plan(restoring, [9, 4, 2, 0, 0, D(40)], **REFERENCE)
    assert first.success and second.success
    assert planner_for(restoring, **REFERENCE) is held and held.nlp_solver is solver
    assert len(PLANNERS) == entries
    # re-solving from a plan's own solution is immediate
    again_first = plan(restoring, TARGET, warm_start=first, **REFERENCE)
    assert again_first.success and again_first.iterations <= 3 < first.iterations
    assert again_first.cost == pytest.approx(first.cost, rel=1e-9)
    # a nearby target from a warm start (states moved to the new target) converges too
    warm = plan(restoring, [9, 4, 2, 0, 0, D(40)], warm_start=first, **REFERENCE)
    assert warm.success


def test_the_planner_cache_is_bounded(ideal: VehicleModel, monkeypatch: pytest.MonkeyPatch) -> None:
    """Eight planners at most, the least recently used out; another structure is another
    planner (these are not built: no NLP is made for them)."""
    assert PLANNERS.maxsize == 8
    monkeypatch.setattr(planner_module, "PLANNERS", BoundedCache[Planner](PLANNERS.maxsize))
    planners = [planner_for(ideal, intervals=10 + k) for k in range(9)]
    assert len(planner_module.PLANNERS) == 8
    assert planner_for(ideal, intervals=18) is planners[8]
    assert planner_for(ideal, intervals=10) is not planners[0]  # evicted, so made anew
    assert planner_for(ideal, intervals=18, obstacles=1) is not planners[8]
    assert not any(p.built for p in planners)


def test_infeasible_in_the_time_is_reported_not_dressed_up(ideal: VehicleModel) -> None:
    """Within the quick bound but still out of reach (the turn costs time): IPOPT says so."""
    result = plan(ideal, [0, 18, 0, 0, 0, 0], t_final=4.0, intervals=30, substeps=2)
    assert not result.success
    assert result.status == "Infeasible_Problem_Detected"
    assert "infeasible" in result.message and "too far or too fast" in result.message


def test_bad_arguments_name_the_argument(ideal: VehicleModel) -> None:
    cases = [
        (lambda: plan(ideal, [1, 2, 3]), "target"),
        (lambda: Planner(ideal, intervals=1), "intervals"),
        (lambda: Planner(ideal, free_time=True), "time_weight"),
        (lambda: Planner(ideal, thrust_min=10, thrust_max=5), "thrust_min"),
        (lambda: Planner(ideal, objective="time"), "objective"),
        (lambda: Planner(ideal, intervals=10, obstacles=1).solve([1, 0, 0, 0, 0, 0]), "obstacles"),
        (lambda: plan(ideal, [1, 0, 0, 0, 0, 0], thrust_min="low"), "thrust_min"),
        (lambda: plan(ideal, [1, 0, 0, 0, 0, 0], obstacles=[1, 2, 3]), "obstacles"),
        (lambda: plan(ideal, [1, 0, 0, 0, 0, 0], [0, 0]), "x0"),
        (lambda: Planner("restoring", intervals=10), "model"),  # type: ignore[arg-type]
    ]
    for call, argument in cases:
        with pytest.raises(InputError) as info:
            call()
        assert info.value.argument == argument, str(info.value)
        assert str(info.value).startswith(f"{argument} ") and "--" not in str(info.value)
    with pytest.raises(InputError, match="intervals must be an integer of at least 2, got 1"):
        Planner(ideal, intervals=1)


def test_a_lagging_thruster_is_refused(ideal: VehicleModel) -> None:
    lagging = build_model(VehicleParams(thruster_time_constant=0.2), terms="ideal")
    with pytest.raises(InputError, match="model must have no thruster lag"):
        Planner(lagging)


def test_the_start_state_is_x0(ideal: VehicleModel) -> None:
    """x0 by position or keyword, a pose at rest or a full state; start= warns, once."""
    planner = planner_for(ideal, intervals=20, t_final=10.0, substeps=1)  # plan()'s too
    pose = [0.5, -0.5, 0.2, 0, 0, D(10)]
    moving = np.concatenate([pose, [0.2, 0, 0, 0, 0, 0]])
    by_position = planner.solve(TARGET, pose)
    by_keyword = planner.solve(TARGET, x0=pose)
    np.testing.assert_array_equal(by_position.trajectory.state, by_keyword.trajectory.state)
    at_rest = np.concatenate([pose, np.zeros(6)])
    np.testing.assert_allclose(by_position.trajectory.state[0], at_rest, rtol=0, atol=1e-12)
    full_state = planner.solve(TARGET, x0=moving)
    np.testing.assert_allclose(full_state.trajectory.state[0], moving, rtol=0, atol=1e-12)
    with pytest.warns(DeprecationWarning, match="start= is deprecated.*x0="):
        old = planner.solve(TARGET, start=pose)
    np.testing.assert_array_equal(old.trajectory.state, by_keyword.trajectory.state)
    with pytest.warns(DeprecationWarning, match="start="):
        via_plan = plan(ideal, TARGET, start=pose, intervals=20, t_final=10.0, substeps=1)
    assert via_plan.cost == pytest.approx(by_keyword.cost, rel=1e-12)
    assert plan(ideal, TARGET, pose, intervals=20, t_final=10.0, substeps=1).success
    with pytest.warns(DeprecationWarning), pytest.raises(InfeasibleRequestError, match="depth"):
        Planner(ideal, intervals=20, depth_window=(-1.0, 1.0)).check(
            start=[0, 0, 5, 0, 0, 0], target=TARGET
        )
    with pytest.raises(InputError, match="start is the old name of x0"):
        planner.solve(TARGET, pose, start=pose)


def test_the_vehicles_thrust_limits_bound_the_plan() -> None:
    """Thrusters limited to 3.5 N in the parameters: the planner plans within them (its own
    -40..40 N intersected), converges, and its warm re-solves keep within them too."""
    model = build_model(VehicleParams(thrust_min=-3.5, thrust_max=3.5), terms="restoring")
    planner = Planner(model, intervals=30, t_final=12.0, substeps=2)
    np.testing.assert_array_equal(planner.thrust_max, [3.5] * 4)
    np.testing.assert_array_equal(planner.thrust_min, [-3.5] * 4)
    assert planner.describe()["thrust_max"] == [3.5] * 4
    result = planner.solve(TARGET)
    assert result.success and result.status == "Solve_Succeeded", result.message
    thrust = result.trajectory.thrust
    assert np.max(np.abs(thrust)) <= 3.5 + 1e-6  # IPOPT's bound tolerance
    assert np.max(np.abs(thrust)) > 3.5 - 1e-6  # and the limit binds
    assert max(planner.resimulation_error(result)) < 1e-4  # the saturation changes nothing
    warm = planner.solve([10.3, 5.2, 2.1, 0, 0, D(47)], warm_start=result)
    assert warm.success and warm.method == "newton"
    assert np.max(np.abs(warm.trajectory.thrust)) <= 3.5 + 1e-9


def test_too_far_for_the_vehicles_thrust_is_refused_before_solving() -> None:
    """2 N a thruster: 8 N move 28.6 kg at most 10.1 m in 12 s from rest to rest, and the
    target is 11.4 m away.  Refused by the check, with nothing built or solved."""
    model = build_model(VehicleParams(thrust_min=-2.0, thrust_max=2.0), terms="restoring")
    planner = Planner(model, intervals=100, t_final=12.0)
    with pytest.raises(InfeasibleRequestError, match=r"too far for the thrust: 11\.4 m") as info:
        planner.solve(TARGET)
    assert "8 N of total thrust" in info.value.reason and "at most 10.1 m" in info.value.reason
    assert not planner.built  # no NLP, no solver: the check refused it
    with pytest.raises(InfeasibleRequestError, match="too far for the thrust"):
        plan(model, TARGET, intervals=100, t_final=12.0)
    # the same limits given to the planner of an unlimited vehicle: the same refusal
    with pytest.raises(InfeasibleRequestError, match="too far for the thrust"):
        Planner(build_model(terms="restoring"), t_final=12.0, thrust_min=-2, thrust_max=2).check(
            None, TARGET
        )
