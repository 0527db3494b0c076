"""The Newton corrector of warm re-solves: the same optimum as the solvers, verified KKT."""

from __future__ import annotations

import multiprocessing
from typing import Any

import casadi as ca
import numpy as np
import pytest

from uv_casadi import InputError, build_model
from uv_casadi.ocp import NewtonCorrector, Planner, PlanResult

D = np.radians
TARGET = [10, 5, 2, 0, 0, D(45)]
NEW = [11, 4, 2.5, 0, 0, D(40)]  # 1.5 m and 5 deg from TARGET
SHORT = dict(intervals=30, t_final=15.0, substeps=2)


@pytest.fixture(scope="module")
def restoring():  # type: ignore[no-untyped-def]
    return build_model(terms="restoring")


def kkt_error(planner: Planner, result: PlanResult, params: np.ndarray) -> float:
    """First-order optimality of a plan, from the NLP's own graph (not the solver's functions).

    Stationarity of the Lagrangian, feasibility, and complementarity with
    multipliers of the right sign, all in one number (inf-norm).
    """
    nlp = planner._nlp
    lam = ca.MX.sym("lam", nlp["g"].size1())
    lagrangian = nlp["f"] + ca.dot(lam, nlp["g"])
    fn = ca.Function("kkt", [nlp["x"], nlp["p"], lam],
                     [ca.gradient(lagrangian, nlp["x"]), nlp["g"]])  # fmt: skip
    w, lam_g, lam_x = (result._warm[k] for k in ("x", "lam_g", "lam_x"))
    grad, g = (np.asarray(v).ravel() for v in fn(w, params, lam_g))
    lbg, ubg, lbx, ubx = planner._lbg, planner._ubg, planner._lbx, planner._ubx
    with np.errstate(invalid="ignore"):  # 0 * inf where a side has no bound
        errors = _kkt_terms(grad, g, w, lam_g, lam_x, lbg, ubg, lbx, ubx)
    return float(max(np.max(e, initial=0.0) for e in errors))  # NaN anywhere: NaN, and fails


def _kkt_terms(*a: np.ndarray) -> list[np.ndarray]:
    grad, g, w, lam_g, lam_x, lbg, ubg, lbx, ubx = a

    def side(lam: np.ndarray, slack: np.ndarray) -> np.ndarray:
        # a multiplier times its slack; a multiplier on a side with no bound is wrong
        return np.where(np.isfinite(slack), np.abs(lam * slack), np.abs(lam))

    return [
        np.abs(grad + lam_x),
        np.maximum(lbg - g, 0), np.maximum(g - ubg, 0),
        np.maximum(lbx - w, 0), np.maximum(w - ubx, 0),
        side(np.maximum(lam_g, 0), ubg - g), side(np.minimum(lam_g, 0), g - lbg),
        side(np.maximum(lam_x, 0), ubx - w), side(np.minimum(lam_x, 0), w - lbx),
    ]  # fmt: skip


def params_for(target: list[float]) -> np.ndarray:
    return np.concatenate([np.zeros(12), np.array(target, dtype=float)])


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_warm_re_solve_is_newton_and_finds_the_solvers_optimum(restoring, solver: str) -> None:  # type: ignore[no-untyped-def]
    planner = Planner(restoring, solver=solver, **SHORT)  # type: ignore[arg-type]
    first = planner.solve(TARGET)
    cold = planner.solve(NEW)
    warm = planner.solve(NEW, warm_start=first)
    assert first.success and cold.success and cold.method == solver
    assert warm.success and warm.method == "newton" and warm.status == "Solve_Succeeded"
    assert "Newton corrector" in warm.message and warm.summary()["method"] == "newton"
    assert warm.cost == pytest.approx(cold.cost, rel=1e-8)
    assert np.allclose(warm.trajectory.thrust, cold.trajectory.thrust, atol=1e-5)
    assert warm.max_violation < 1e-8
    assert kkt_error(planner, warm, params_for(NEW)) < 1e-7
    # a sequence of re-solves, each from the last: the user asking targets in a row
    prev = warm
    for k in range(1, 4):
        target = [11 - 0.3 * k, 4 + 0.2 * k, 2.5, 0, 0, D(40 + 2 * k)]
        prev = planner.solve(target, warm_start=prev)
        assert prev.success and prev.method == "newton"
        assert kkt_error(planner, prev, params_for(target)) < 1e-7


def test_a_new_start_state_is_corrected_too(restoring) -> None:  # type: ignore[no-untyped-def]
    planner = Planner(restoring, **SHORT)  # type: ignore[arg-type]
    first = planner.solve(TARGET)
    start = np.zeros(12)
    start[:3], start[6] = [0.3, -0.2, 0.1], 0.2  # moved, and moving ahead at 0.2 m/s
    warm = planner.solve(TARGET, start=start, warm_start=first)
    cold = planner.solve(TARGET, start=start)
    assert warm.method == "newton" and warm.success
    assert warm.cost == pytest.approx(cold.cost, rel=1e-8)
    assert np.allclose(warm.trajectory.state[0], start)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_active_thrust_bounds_and_a_changing_active_set(restoring, solver: str) -> None:  # type: ignore[no-untyped-def]
    """With |f| <= 3 N the plan rides its bounds; the next plan rides them longer."""
    planner = Planner(restoring, thrust_min=-3.0, thrust_max=3.0, solver=solver, **SHORT)  # type: ignore[arg-type]
    target = [10.3, 5.2, 2.1, 0, 0, D(47)]
    first = planner.solve(TARGET)
    warm = planner.solve(target, warm_start=first)
    reference = Planner(restoring, thrust_min=-3.0, thrust_max=3.0, warm_newton=False, **SHORT)  # type: ignore[arg-type]
    by_ipopt = reference.solve(target, warm_start=first)
    on_bound = [int(np.sum(np.abs(r.trajectory.thrust[:-1]) > 3.0 - 1e-7)) for r in (first, warm)]
    assert on_bound[0] > 0 and on_bound[1] != on_bound[0]  # the active set changed
    assert warm.success and warm.method == "newton" and by_ipopt.method == "ipopt"
    assert warm.cost == pytest.approx(by_ipopt.cost, rel=1e-8)
    assert np.allclose(warm.trajectory.thrust, by_ipopt.trajectory.thrust, atol=1e-5)
    assert np.all(np.abs(warm.trajectory.thrust) <= 3.0 + 1e-9)
    assert kkt_error(planner, warm, params_for(target)) < 1e-7


def test_an_active_obstacle_moves(restoring) -> None:  # type: ignore[no-untyped-def]
    planner = Planner(restoring, obstacles=1, **SHORT)  # type: ignore[arg-type]
    reference = Planner(restoring, obstacles=1, warm_newton=False, **SHORT)  # type: ignore[arg-type]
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


def test_far_targets_fall_back_to_the_solver_quickly(restoring) -> None:  # type: ignore[no-untyped-def]
    planner = Planner(restoring, **SHORT)  # type: ignore[arg-type]
    first = planner.solve(TARGET)
    far = [-8, 0, 0, 0, 0, 0]
    corrector = planner._newton()
    assert corrector is not None
    guess = planner._shifted(first, np.zeros(12), np.array(far, float))
    attempt = corrector.solve(guess, first._warm["lam_g"], first._warm["lam_x"], params_for(far))
    assert not attempt.success and "diverge" in attempt.reason and attempt.iterations <= 6
    result = planner.solve(far, warm_start=first)
    assert result.success and result.method == "ipopt"
    assert kkt_error(planner, result, params_for(far)) < 1e-6


def test_where_there_is_no_corrector(restoring) -> None:  # type: ignore[no-untyped-def]
    # a free duration couples every stage: no band, the solver re-solves
    free = Planner(restoring, free_time=True, time_weight=5.0, **SHORT)  # type: ignore[arg-type]
    first = free.solve(TARGET)
    assert free.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first).method == "ipopt"
    # asked not to
    off = Planner(restoring, warm_newton=False, **SHORT)  # type: ignore[arg-type]
    first = off.solve(TARGET)
    assert off.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first).method == "ipopt"
    # a quasi-Newton IPOPT has no exact Hessian to correct with
    quasi = Planner(restoring, solver_options={"ipopt.hessian_approximation": "limited-memory"},
                    **SHORT)  # type: ignore[arg-type]  # fmt: skip
    first = quasi.solve(TARGET)
    again = quasi.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first)
    assert again.method == "ipopt" and again.success
    with pytest.raises(InputError, match="warm_newton must be True or False, got 'yes'"):
        Planner(restoring, warm_newton="yes")  # type: ignore[arg-type]


def test_the_kkt_matrix_is_banded_stage_by_stage(restoring) -> None:  # type: ignore[no-untyped-def]
    """The half-bandwidth does not grow with the number of intervals (O(N) solves)."""
    widths = []
    for n in (10, 40):
        planner = Planner(restoring, intervals=n, t_final=15.0, substeps=1)
        planner.build()
        corrector = planner._newton()
        assert isinstance(corrector, NewtonCorrector)
        widths.append((corrector.kl, corrector.ku))
    assert widths[0] == widths[1] and max(widths[0]) < 2 * (12 + 4)


def test_rate_bound_waypoint_and_target_tolerance(restoring) -> None:  # type: ignore[no-untyped-def]
    """Rows that couple neighbouring stages (the rate bound), a waypoint's rows inside the
    plan, and a terminal box: active at the optimum, and corrected as such."""
    opts = dict(rate_max=1.0, waypoints=[0.5], target_tolerance=(0.05, D(1.0)), **SHORT)
    planner = Planner(restoring, **opts)  # type: ignore[arg-type]
    reference = Planner(restoring, warm_newton=False, **opts)  # type: ignore[arg-type]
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
    params = np.concatenate([params_for(target), [5.2, 3, 1.0]])
    assert kkt_error(planner, warm, params) < 1e-7


def test_depth_window_at_the_start_and_another_structure(restoring) -> None:  # type: ignore[no-untyped-def]
    """Starting at the surface with the window's edge there, the solvers leave small
    multipliers on the neighbouring stages' depth bounds; only bounds actually held count
    as active.  A plan of another structure is refused as a warm start, in words."""
    planner = Planner(restoring, depth_window=(0.0, 3.0), **SHORT)  # type: ignore[arg-type]
    first = planner.solve(TARGET)
    held = np.abs(first.trajectory.state[:, 2]) < 1e-6
    assert held[0] and not held[1:].any()
    target = [10.2, 5.1, 2.05, 0, 0, D(46)]
    warm = planner.solve(target, warm_start=first)
    assert warm.success and warm.method == "newton"
    assert kkt_error(planner, warm, params_for(target)) < 1e-7
    assert warm.trajectory.state[:, 2].min() >= -1e-9
    other = Planner(restoring, obstacles=1, **SHORT)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="warm_start: that plan has another problem structure"):
        other.solve(TARGET, obstacles=[[5, 2.5, 1, 1.0]], warm_start=first)


def _re_solve_in_child(planner: Planner, first: PlanResult, queue: Any) -> None:
    queue.put(planner.solve([10.3, 5, 2, 0, 0, D(46)], warm_start=first).method)


def test_a_forked_process_re_solves_too(restoring) -> None:  # type: ignore[no-untyped-def]
    """The corrector evaluates on a helper thread; a forked child (multiprocessing on
    Linux) must get a thread of its own rather than wait for its parent's."""
    planner = Planner(restoring, intervals=20, t_final=10.0, substeps=1)
    first = planner.solve([10, 5, 2, 0, 0, D(45)])
    assert planner.solve([10.2, 5, 2, 0, 0, D(45)], warm_start=first).method == "newton"
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_re_solve_in_child, args=(planner, first, queue))
    child.start()
    try:
        assert queue.get(timeout=120) == "newton"
    finally:
        child.join(timeout=10)
        if child.is_alive():
            child.kill()


def test_a_free_duration_is_not_banded(restoring) -> None:  # type: ignore[no-untyped-def]
    """T enters every stage's dynamics: its column makes the KKT matrix dense, and the
    corrector declines it (the planner does not even try)."""
    planner = Planner(restoring, free_time=True, time_weight=5.0, intervals=20, t_final=10.0)
    planner.build()
    fns = [planner.solver.get_function(n) for n in ("nlp_grad", "nlp_jac_g", "nlp_hess_l")]
    stages = np.minimum(np.arange(planner.n_w) // 16, 20)
    args = (stages, planner._lbg, planner._ubg, planner._lbx, planner._ubx)
    with pytest.raises(ValueError, match="KKT half-bandwidth"):
        NewtonCorrector(*fns, *args)
    assert NewtonCorrector.try_build(*fns, *args) is None
    assert planner.warm_newton is False
