"""The Newton corrector of warm re-solves: the same optimum as the solvers, verified KKT."""

from __future__ import annotations

import multiprocessing
import multiprocessing.queues
from typing import Any

import casadi as ca
import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel
from uv_casadi.ocp import NewtonCorrector, NotBandedError, Planner, PlanResult, planner_for
from uv_casadi.ocp.solvers import DERIVATIVES

from .ocp_checks import TARGET, D, kkt_error, params_for

NEW = [11, 4, 2.5, 0, 0, D(40)]  # 1.5 m and 5 deg from TARGET
SHORT: dict[str, Any] = {"intervals": 30, "t_final": 15.0, "substeps": 2}


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_warm_re_solve_is_newton_and_finds_the_solvers_optimum(
    restoring: VehicleModel, solver: str
) -> None:
    planner = planner_for(restoring, solver=solver, **SHORT)  # shared with the other tests
    first = planner.solve(TARGET)
    cold = planner.solve(NEW)
    warm = planner.solve(NEW, warm_start=first)
    assert first.success and cold.success and cold.method == solver
    assert warm.success and warm.method == "newton" and warm.status == "Solve_Succeeded"
    assert "Newton corrector" in warm.message and warm.summary()["method"] == "newton"
    assert warm.cost == pytest.approx(cold.cost, rel=1e-8)
    assert np.allclose(warm.trajectory.thrust, cold.trajectory.thrust, atol=1e-5)
    assert warm.max_violation < 1e-8
    assert kkt_error(planner, warm, params_for(restoring, NEW)) < 1e-7
    # a sequence of re-solves, each from the last: the user asking targets in a row
    prev = warm
    for k in range(1, 4):
        target = [11 - 0.3 * k, 4 + 0.2 * k, 2.5, 0, 0, D(40 + 2 * k)]
        prev = planner.solve(target, warm_start=prev)
        assert prev.success and prev.method == "newton"
        assert kkt_error(planner, prev, params_for(restoring, target)) < 1e-7


def test_a_new_start_state_is_corrected_too(restoring: VehicleModel) -> None:
    planner = planner_for(restoring, **SHORT)
    first = planner.solve(TARGET)
    start = np.zeros(12)
    start[:3], start[6] = [0.3, -0.2, 0.1], 0.2  # moved, and moving ahead at 0.2 m/s
    warm = planner.solve(TARGET, start, warm_start=first)
    cold = planner.solve(TARGET, x0=start)
    assert warm.method == "newton" and warm.success
    assert warm.cost == pytest.approx(cold.cost, rel=1e-8)
    assert np.allclose(warm.trajectory.state[0], start)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_active_thrust_bounds_and_a_changing_active_set(
    restoring: VehicleModel, solver: str
) -> None:
    """With |f| <= 3 N the plan rides its bounds; the next plan rides them longer."""
    planner = Planner(restoring, thrust_min=-3.0, thrust_max=3.0, solver=solver, **SHORT)
    target = [10.3, 5.2, 2.1, 0, 0, D(47)]
    first = planner.solve(TARGET)
    warm = planner.solve(target, warm_start=first)
    reference = Planner(restoring, thrust_min=-3.0, thrust_max=3.0, warm_newton=False, **SHORT)
    by_ipopt = reference.solve(target, warm_start=first)
    on_bound = [int(np.sum(np.abs(r.trajectory.thrust[:-1]) > 3.0 - 1e-7)) for r in (first, warm)]
    assert on_bound[0] > 0 and on_bound[1] != on_bound[0]  # the active set changed
    assert warm.success and warm.method == "newton" and by_ipopt.method == "ipopt"
    assert warm.cost == pytest.approx(by_ipopt.cost, rel=1e-8)
    assert np.allclose(warm.trajectory.thrust, by_ipopt.trajectory.thrust, atol=1e-5)
    assert np.all(np.abs(warm.trajectory.thrust) <= 3.0 + 1e-9)
    assert kkt_error(planner, warm, params_for(restoring, target)) < 1e-7


def test_an_active_obstacle_moves(restoring: VehicleModel) -> None:
    planner = Planner(restoring, obstacles=1, **SHORT)
    reference = Planner(restoring, obstacles=1, warm_newton=False, **SHORT)
    first = planner.solve(TARGET, obstacles=[5, 2.5, 1, 1.0])
    moved = [5.3, 2.5, 1.2, 1.1]
    warm = planner.solve(TARGET, obstacles=moved, warm_start=first)
    by_ipopt = reference.solve(TARGET, obstacles=moved, warm_start=first)
    assert warm.success and warm.method == "newton"
    assert warm.cost == pytest.approx(by_ipopt.cost, rel=1e-8)
    # the hull keeps clear of the sphere by the margin, touching it somewhere
    pos = warm.trajectory.state[:, :3]
    gap = np.linalg.norm(pos - moved[:3], axis=1) - (
        moved[3] + restoring.params.hull_radius + planner.clearance
    )
    assert gap.min() == pytest.approx(0.0, abs=1e-7)


def test_far_targets_fall_back_to_the_solver_quickly(restoring: VehicleModel) -> None:
    planner = planner_for(restoring, **SHORT)
    first = planner.solve(TARGET)
    far = [-8, 0, 0, 0, 0, 0]
    corrector = planner.corrector
    assert corrector is not None and first.solution is not None
    guess = planner.shifted_guess(first, planner.request(far))
    attempt = corrector.solve(
        guess, first.solution.lam_g, first.solution.lam_x, params_for(restoring, far)
    )
    assert not attempt.success and "diverge" in attempt.reason and attempt.iterations <= 6
    result = planner.solve(far, warm_start=first)
    assert result.success and result.method == "ipopt"
    assert kkt_error(planner, result, params_for(restoring, far)) < 1e-6


def test_where_there_is_no_corrector(restoring: VehicleModel) -> None:
    # a free duration couples every stage: no band, the solver re-solves
    free = planner_for(restoring, free_time=True, time_weight=5.0, **SHORT)
    first = free.solve(TARGET)
    assert free.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first).method == "ipopt"
    # asked not to
    off = Planner(restoring, warm_newton=False, **SHORT)
    first = off.solve(TARGET)
    assert off.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first).method == "ipopt"
    # a quasi-Newton IPOPT has no exact Hessian to correct with (warm-started here from the
    # exact planner's plan: the same structure)
    quasi = Planner(restoring, solver_options={"ipopt.hessian_approximation": "limited-memory"},
                    **SHORT)  # fmt: skip
    assert quasi.corrector is None and not quasi.solvers.has_exact_derivatives
    again = quasi.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first)
    assert again.method == "ipopt" and again.success
    with pytest.raises(InputError, match=r"warm_newton must be a bool \(True or False\), got str"):
        Planner(restoring, warm_newton="yes")  # type: ignore[arg-type]


def test_the_kkt_matrix_is_banded_stage_by_stage(restoring: VehicleModel) -> None:
    """The half-bandwidth does not grow with the number of intervals (O(N) solves)."""
    widths = []
    for n in (10, 40):
        planner = Planner(restoring, intervals=n, t_final=15.0, substeps=1)
        planner.build()
        corrector = planner.corrector
        assert isinstance(corrector, NewtonCorrector)
        widths.append((corrector.kl, corrector.ku))
    assert widths[0] == widths[1] and max(widths[0]) < 2 * (12 + 4)


def test_rate_bound_waypoint_and_target_tolerance(restoring: VehicleModel) -> None:
    """Rows that couple neighbouring stages (the rate bound), a waypoint's rows inside the
    plan, and a terminal box: active at the optimum, and corrected as such."""
    opts = {"rate_max": 1.0, "waypoints": [0.5], "target_tolerance": (0.05, D(1.0)), **SHORT}
    planner = Planner(restoring, **opts)
    reference = Planner(restoring, warm_newton=False, **opts)
    first = planner.solve([10, 5, 1.44, 0, 0, D(45)], waypoints=[[5, 3, 1.0]])
    target = [10.4, 5.3, 1.44, 0, 0, D(48)]
    warm = planner.solve(target, waypoints=[[5.2, 3, 1.0]], warm_start=first)
    by_ipopt = reference.solve(target, waypoints=[[5.2, 3, 1.0]], warm_start=first)
    assert warm.success and warm.method == "newton" and by_ipopt.method == "ipopt"
    assert warm.cost == pytest.approx(by_ipopt.cost, rel=1e-7)
    assert np.allclose(warm.trajectory.thrust, by_ipopt.trajectory.thrust, atol=1e-4)
    rate = np.abs(np.diff(warm.trajectory.thrust[:-1], axis=0)) / (15.0 / 30)
    assert rate.max() == pytest.approx(1.0, abs=1e-7)  # the rate bound holds, and binds
    end_error = np.abs(warm.trajectory.state[-1, :3] - target[:3])
    assert end_error.max() == pytest.approx(0.05, abs=1e-8)  # the end sits on its box
    assert np.allclose(warm.trajectory.state[15, :3], [5.2, 3, 1.0], atol=1e-8)
    params = params_for(restoring, target, 5.2, 3, 1.0)
    assert kkt_error(planner, warm, params) < 1e-7


def test_depth_window_at_the_start_and_another_structure(restoring: VehicleModel) -> None:
    """Starting at the surface with the window's edge there, the solvers leave small
    multipliers on the neighbouring stages' depth bounds; only bounds actually held count
    as active.  A plan of another structure is refused as a warm start, in words."""
    planner = Planner(restoring, depth_window=(0.0, 3.0), **SHORT)
    first = planner.solve(TARGET)
    held = np.abs(first.trajectory.state[:, 2]) < 1e-6
    assert held[0] and not held[1:].any()
    target = [10.2, 5.1, 2.05, 0, 0, D(46)]
    warm = planner.solve(target, warm_start=first)
    assert warm.success and warm.method == "newton"
    assert kkt_error(planner, warm, params_for(restoring, target)) < 1e-7
    assert warm.trajectory.state[:, 2].min() >= -1e-9
    other = Planner(restoring, obstacles=1, **SHORT)
    with pytest.raises(InputError, match="warm_start is a plan of another problem structure"):
        other.solve(TARGET, obstacles=[[5, 2.5, 1, 1.0]], warm_start=first)


def _re_solve_in_child(
    planner: Planner, first: PlanResult, queue: multiprocessing.queues.Queue[str]
) -> None:
    queue.put(planner.solve([10.3, 5, 2, 0, 0, D(46)], warm_start=first).method)


def test_a_forked_process_re_solves_too(restoring: VehicleModel) -> None:
    """The corrector evaluates on a helper thread; a forked child (multiprocessing on
    Linux) must get a thread of its own rather than wait for its parent's."""
    planner = planner_for(restoring, intervals=20, t_final=10.0, substeps=1)
    first = planner.solve([10, 5, 2, 0, 0, D(45)])
    assert planner.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first).method == "newton"
    ctx = multiprocessing.get_context("fork")
    queue: multiprocessing.queues.Queue[str] = ctx.Queue()
    child = ctx.Process(target=_re_solve_in_child, args=(planner, first, queue))
    child.start()
    try:
        assert queue.get(timeout=120) == "newton"
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.kill()


def test_a_free_duration_is_not_banded(restoring: VehicleModel) -> None:
    """T enters every stage's dynamics: its column makes the KKT matrix dense, and the
    corrector declines it (the planner does not even try)."""
    planner = planner_for(restoring, free_time=True, time_weight=5.0, **SHORT)
    tr = planner.transcription
    grad, jac_g, hess_l = (planner.nlp_solver.get_function(n) for n in DERIVATIVES)
    args = (tr.layout.stage_of_variable, tr.lbg, tr.ubg, tr.lbx, tr.ubx)
    with pytest.raises(NotBandedError, match="KKT half-bandwidth") as info:
        NewtonCorrector(grad, jac_g, hess_l, *args)
    assert info.value.bandwidth > 200
    assert NewtonCorrector.try_build(grad, jac_g, hess_l, *args) is None
    assert planner.corrector is None and planner.warm_newton is False


def test_try_build_declines_only_what_is_not_banded() -> None:
    """Any other problem (here a constraint on no variable) is an error, not 'not banded'."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    nlp = {"x": x, "p": p, "f": ca.sumsqr(x), "g": ca.vertcat(x[0] + x[1], p)}
    solver = ca.nlpsol("s", "ipopt", nlp, {"print_time": False, "ipopt.print_level": 0,
                                           "ipopt.sb": "yes"})  # fmt: skip
    grad, jac_g, hess_l = (solver.get_function(n) for n in DERIVATIVES)
    bounds = (np.zeros(2), np.zeros(2), np.full(2, -np.inf), np.full(2, np.inf))
    with pytest.raises(ValueError, match="a constraint depends on no decision variable"):
        NewtonCorrector.try_build(grad, jac_g, hess_l, np.zeros(2, dtype=int), *bounds)
