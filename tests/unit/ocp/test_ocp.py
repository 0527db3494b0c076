"""Trajectory optimisation: consistency, optimality, constraints, refusals, re-solves."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from uv_casadi import CompilerWarning, InputError, build_model, simulate
from uv_casadi.model.kinematics import rotation_matrices
from uv_casadi.ocp import InfeasibleRequestError, Planner, plan

D = np.radians
POS_TOL = 0.01  # m, re-simulated end position
ATT_TOL = D(0.5)  # rad, re-simulated end attitude (geodesic)
SUITE = [
    (8, 0, 0, 0, 0, 0), (-8, 0, 0, 0, 0, 0), (0, 8, 0, 0, 0, 0), (0, -8, 0, 0, 0, 0),
    (0, 0, 5, 0, 0, 0), (0, 0, -5, 0, 0, 0), (6, 6, 0, 0, 0, D(45)), (6, -6, 2, 0, 0, D(-45)),
    (-6, 6, 0, 0, 0, D(90)), (-6, -6, -2, 0, 0, D(180)), (0, 0, 0, 0, 0, D(180)),
    (5, 0, 0, 0, 0, D(180)), (0, 5, 0, 0, 0, D(90)), (10, 5, 2, 0, 0, D(45)), (3, 3, 3, 0, 0, 0),
    (-3, 3, -3, 0, 0, D(-90)), (8, 2, -1, 0, 0, D(20)), (2, -8, 1, 0, 0, D(-120)),
    (0, 0, 3, 0, 0, D(90)), (-5, 0, 3, 0, 0, 0),
]  # fmt: skip


@pytest.fixture(scope="module")
def presets():  # type: ignore[no-untyped-def]
    return {name: build_model(terms=name) for name in ("ideal", "restoring", "full")}


def geodesic(a: np.ndarray, b: np.ndarray) -> float:
    ra, rb = rotation_matrices(np.array([a, b]))
    return float(np.arccos(np.clip((np.trace(ra.T @ rb) - 1) / 2, -1, 1)))


def resimulate(model, result, factor: int = 10):  # type: ignore[no-untyped-def]
    traj = result.trajectory
    h = traj.t[1] - traj.t[0]
    profile = np.repeat(traj.thrust[:-1], factor, axis=0)
    return simulate(model, profile, dt=h / factor, x0=traj.state[0])


def test_reference_manoeuvre_cost() -> None:
    """The issue's reference: restoring, to (10, 5, 2) m, yaw 45 deg, 20 s, 100 intervals."""
    model = build_model(terms="restoring")
    result = plan(model, [10, 5, 2, 0, 0, D(45)], intervals=100, t_final=20.0, substeps=1)
    assert result.success and result.status == "Solve_Succeeded"
    assert result.cost == pytest.approx(258.94, abs=0.01)
    assert result.max_violation < 1e-8


@pytest.mark.parametrize(
    ("preset", "intervals", "substeps"), [("ideal", 50, 2), ("restoring", 50, 2), ("full", 100, 4)]
)
def test_plan_re_simulates_to_the_target(
    presets, preset: str, intervals: int, substeps: int
) -> None:  # type: ignore[no-untyped-def]
    """The full model is unstable in cruise (Munk moment): an open-loop re-simulation
    magnifies integration error, so its plan uses RK4 steps of 0.05 s."""
    model = presets[preset]
    target = np.array([10, 5, 2, 0, 0, D(45)])
    planner = Planner(model, intervals=intervals, t_final=20.0, substeps=substeps)
    result = planner.solve(target)
    assert result.success, result.message
    fine = resimulate(model, result)
    end = fine.final_state
    assert np.linalg.norm(end[:3] - target[:3]) < POS_TOL
    assert geodesic(end[3:6], target[3:6]) < ATT_TOL
    assert np.max(np.abs(end[6:])) < 0.01
    pos_err, att_err = planner.resimulation_error(result)  # the same check, built in
    assert pos_err < POS_TOL and att_err < ATT_TOL


def test_coarse_plan_of_the_unstable_hull_is_flagged(presets) -> None:  # type: ignore[no-untyped-def]
    planner = Planner(presets["full"], intervals=20, t_final=20.0, substeps=1)
    result = planner.solve([10, 5, 2, 0, 0, D(45)])
    assert result.success
    pos_err, att_err = planner.resimulation_error(result)
    assert pos_err > 0.05 or att_err > D(5)  # converged, but not a real plan: raise substeps


@pytest.mark.parametrize("preset", ["ideal", "restoring"])
def test_energy_optimal_surge_is_the_double_integrator_optimum(presets, preset: str) -> None:  # type: ignore[no-untyped-def]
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
def test_suite_of_targets_all_converge_with_reversible_thrust(presets, preset: str) -> None:  # type: ignore[no-untyped-def]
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


def test_one_way_thrust_on_the_full_model(presets) -> None:  # type: ignore[no-untyped-def]
    """0..40 N: only drag slows the vehicle, so the end speed has a tolerance and the horizon
    is long.  Targets ahead (with room to coast) succeed; behind, to the side, a depth change
    close ahead, a heading reversal on the spot either succeed or are reported infeasible
    with the one-way reason (a local verdict: IPOPT's restoration phase)."""
    planner = Planner(presets["full"], intervals=30, t_final=60.0, substeps=2, thrust_min=0.0,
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
            assert result.status == "Infeasible_Problem_Detected", result.message
            assert "one-way thrust" in result.message and "nothing but drag" in result.message
            assert "coasting from 1 m/s down to 0.25 m/s takes 8.5 m" in result.message
    succeeded = [t for t, status in outcomes if status == "Solve_Succeeded"]
    assert len(succeeded) >= len(ONE_WAY_AHEAD) + 2


def test_constraints_hold_on_the_grid_and_between(presets) -> None:  # type: ignore[no-untyped-def]
    model = presets["restoring"]
    obstacle = np.array([5.0, 0.3, 0.2, 1.0])
    planner = Planner(model, intervals=60, t_final=20.0, substeps=2, thrust_min=-20,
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
    hull = model.params.hull_radius
    d_grid = np.linalg.norm(traj.position - obstacle[:3], axis=1)
    assert d_grid.min() >= obstacle[3] + hull + 0.2 - 1e-6
    # between grid points, on a 10x finer re-simulation: within the stated margins
    fine = resimulate(model, result)
    d_fine = np.linalg.norm(fine.position - obstacle[:3], axis=1)
    assert d_fine.min() >= obstacle[3] + hull  # the 0.2 m clearance absorbs the gaps
    assert fine["z"].min() >= -0.5 - 0.02 and fine["z"].max() <= 0.5 + 0.02


def test_waypoints_and_free_time(presets) -> None:  # type: ignore[no-untyped-def]
    model = presets["ideal"]
    result = plan(model, [8, 0, 0, 0, 0, 0], waypoints=[[4, 2, 0]], waypoint_times=[0.5],
                  intervals=40, t_final=20.0, substeps=2)  # fmt: skip
    assert result.success
    np.testing.assert_allclose(result.trajectory.position[20], [4, 2, 0], atol=1e-8)
    fastest = plan(model, [8, 0, 0, 0, 0, 0], intervals=40, free_time=True, objective="time",
                   t_final=10.0, substeps=2)  # fmt: skip
    assert fastest.success
    bang_bang = np.sqrt(4 * 8.0 * model.params.mass / 160.0)  # all thrust at 40 N, no rotation
    assert bang_bang <= fastest.t_final < 1.15 * bang_bang
    assert np.max(np.abs(fastest.trajectory.thrust)) == pytest.approx(40.0, abs=1e-4)


def test_one_build_for_many_targets_and_warm_start(presets) -> None:  # type: ignore[no-untyped-def]
    model = presets["restoring"]
    first = plan(model, [10, 5, 2, 0, 0, D(45)], intervals=40, substeps=2)
    planners = [v for k, v in model._cache.items() if isinstance(k, tuple) and k[0] == "planner"]
    second = plan(model, [9, 4, 2, 0, 0, D(40)], intervals=40, substeps=2)
    again = [v for k, v in model._cache.items() if isinstance(k, tuple) and k[0] == "planner"]
    assert len(again) == len(planners) and first.success and second.success
    # re-solving from a plan's own solution is immediate
    again_first = plan(model, [10, 5, 2, 0, 0, D(45)], intervals=40, substeps=2, warm_start=first)
    assert again_first.success and again_first.iterations <= 3 < first.iterations
    assert again_first.cost == pytest.approx(first.cost, rel=1e-9)
    # a nearby target from a warm start (states moved to the new target) converges too
    warm = plan(model, [9, 4, 2, 0, 0, D(40)], intervals=40, substeps=2, warm_start=first)
    assert warm.success


def test_impossible_requests_are_refused_in_words(presets) -> None:  # type: ignore[no-untyped-def]
    ideal = presets["ideal"]
    with pytest.raises(InfeasibleRequestError, match="surge speed can only grow"):
        plan(ideal, [5, 0, 0, 0, 0, 0], thrust_min=0.0, intervals=20)
    with pytest.raises(InfeasibleRequestError, match="surge speed can only grow"):
        plan(ideal, [0, 0, 0, 0, 0, D(90)], thrust_min=0.0, intervals=20)  # even to turn
    with pytest.raises(InfeasibleRequestError, match=r"at most 0\.5 m"):
        plan(ideal, [5, 0, 0, 0, 0, 0], thrust_min=0.0, end_speed_tolerance=0.05,
             t_final=10.0, intervals=20)  # fmt: skip
    with pytest.raises(InfeasibleRequestError, match="too far"):
        plan(presets["full"], [500, 0, 0, 0, 0, 0], t_final=10.0, intervals=20)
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


def test_infeasible_in_the_time_is_reported_not_dressed_up(presets) -> None:  # type: ignore[no-untyped-def]
    """Within the quick bound but still out of reach (the turn costs time): IPOPT says so."""
    result = plan(presets["ideal"], [0, 18, 0, 0, 0, 0], t_final=4.0, intervals=30, substeps=2)
    assert not result.success
    assert result.status == "Infeasible_Problem_Detected"
    assert "infeasible" in result.message and "too far or too fast" in result.message


def test_bad_arguments(presets) -> None:  # type: ignore[no-untyped-def]
    model = presets["ideal"]
    with pytest.raises(InputError, match="target"):
        plan(model, [1, 2, 3])
    with pytest.raises(InputError, match="intervals"):
        Planner(model, intervals=1)
    with pytest.raises(InputError, match="time_weight"):
        Planner(model, free_time=True)
    with pytest.raises(InputError, match="thrust_min"):
        Planner(model, thrust_min=10, thrust_max=5)
    with pytest.raises(InputError, match="objective"):
        Planner(model, objective="time")
    with pytest.raises(InputError, match="obstacles"):
        Planner(model, intervals=10, obstacles=1).solve([1, 0, 0, 0, 0, 0])
    with pytest.raises(InputError, match="thrust_min"):
        plan(model, [1, 0, 0, 0, 0, 0], thrust_min="low")


def test_fatrop_and_ipopt_find_the_same_reference_plan() -> None:
    """Two solvers, one NLP (stage-wise ordered): the same optimum, state by state."""
    model = build_model(terms="restoring")
    target = [10, 5, 2, 0, 0, D(45)]
    by_ipopt = Planner(model, intervals=100, t_final=20.0, substeps=1).solve(target)
    by_fatrop = Planner(model, intervals=100, t_final=20.0, substeps=1, solver="fatrop").solve(
        target
    )
    assert by_ipopt.success and by_fatrop.success and by_fatrop.status == "Solve_Succeeded"
    assert by_fatrop.cost == pytest.approx(258.94, abs=0.01)
    assert by_fatrop.cost == pytest.approx(by_ipopt.cost, rel=1e-7)
    assert np.allclose(by_fatrop.trajectory.state, by_ipopt.trajectory.state, atol=1e-5)
    assert np.allclose(by_fatrop.trajectory.thrust, by_ipopt.trajectory.thrust, atol=1e-4)


def test_fatrop_handles_waypoints_obstacles_and_warm_starts(presets) -> None:  # type: ignore[no-untyped-def]
    """Constraints of single stages (a waypoint, an obstacle at every stage) keep FATROP's
    stage structure; its plan meets them and agrees with IPOPT's."""
    opts = dict(intervals=40, t_final=20.0, substeps=2, obstacles=1, waypoints=[0.5],
                target_tolerance=(0.0, 0.0))  # fmt: skip
    obstacle, waypoint = [[4.0, 1.0, 0.0, 1.0]], [[4.0, -1.5, 0.5]]
    target = [8, 0, 0, 0, 0, 0]
    results = {}
    for solver in ("ipopt", "fatrop"):
        planner = Planner(presets["restoring"], solver=solver, **opts)  # type: ignore[arg-type]
        results[solver] = planner.solve(target, obstacles=obstacle, waypoints=waypoint)
        assert results[solver].success, results[solver].message
    res = results["fatrop"]
    pos = res.trajectory.state[:, :3]
    assert np.allclose(pos[20], waypoint[0], atol=1e-6)
    hull = presets["restoring"].params.hull_radius + 0.2
    assert np.min(np.linalg.norm(pos - obstacle[0][:3], axis=1)) >= 1.0 + hull - 1e-6
    assert res.cost == pytest.approx(results["ipopt"].cost, rel=1e-6)
    warm = planner.solve([8.5, 0.2, 0, 0, 0, 0], obstacles=obstacle, waypoints=waypoint,
                         warm_start=res)  # fmt: skip
    assert warm.success


def test_waypoints_must_fall_on_their_own_inner_grid_points(presets) -> None:  # type: ignore[no-untyped-def]
    model = presets["ideal"]
    for fractions in ([0.975], [0.01], [0.5, 0.51]):  # stage N, stage 0, one stage twice
        with pytest.raises(InputError, match="waypoints: each must fall on its own grid point"):
            Planner(model, intervals=20, waypoints=fractions)
    Planner(model, intervals=20, waypoints=[0.05, 0.95])  # stages 1 and 19 are fine


def test_an_unwritable_cache_is_a_compilation_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """Files are written whole or not at all: a failed write is reported, nothing is left."""
    from uv_casadi.simulation.compiled import CFLAGS, CompilationError, build_library

    monkeypatch.setenv("UV_CASADI_CACHE_DIR", "/proc")  # exists, and nothing can be made in it
    with pytest.raises(CompilationError):
        build_library("int uv_probe(void) { return 1; }", "uv_probe", CFLAGS)


def test_fatrop_refuses_what_couples_the_stages(presets) -> None:  # type: ignore[no-untyped-def]
    model = presets["ideal"]
    with pytest.raises(InputError, match=r"fatrop.*fixed time and no rate_max"):
        Planner(model, solver="fatrop", free_time=True, objective="time")
    with pytest.raises(InputError, match=r"fatrop.*fixed time and no rate_max"):
        Planner(model, solver="fatrop", rate_max=5.0)
    with pytest.raises(InputError, match="solver must be 'ipopt' or 'fatrop', got 'snopt'"):
        Planner(model, solver="snopt")
    with pytest.raises(InputError, match="compiled must be True or False"):
        Planner(model, compiled="yes")  # type: ignore[arg-type]


def test_compiled_nlp_is_cached_on_disk_and_agrees(
    presets, tmp_path: object, monkeypatch: pytest.MonkeyPatch
) -> None:  # type: ignore[no-untyped-def]
    """The one test that compiles an NLP (the ideal model: a few seconds of gcc).  The
    compiled functions give the interpreted plan; a second planner of the same structure
    loads the library from the cache with no compiler at all."""
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    model = presets["ideal"]
    target = [6, 3, 1, 0, 0, D(30)]
    opts = dict(intervals=30, t_final=15.0, substeps=2, solver="fatrop")
    interpreted = Planner(model, **opts).solve(target)  # type: ignore[arg-type]
    first = Planner(model, compiled=True, **opts)  # type: ignore[arg-type]
    compiled = first.solve(target)
    assert first.compiled_library is not None
    assert compiled.success and interpreted.success
    assert compiled.cost == pytest.approx(interpreted.cost, rel=1e-9)
    assert np.allclose(compiled.trajectory.state, interpreted.trajectory.state, atol=1e-8)
    monkeypatch.setenv("CC", "/nonexistent/cc")  # any compilation would now fail
    second = Planner(model, compiled=True, **opts)  # type: ignore[arg-type]
    again = second.solve(target)
    assert second.compiled_library == first.compiled_library
    assert again.cost == pytest.approx(compiled.cost, rel=1e-12)
    warm = second.solve([6.5, 3, 1, 0, 0, D(30)], warm_start=again)
    assert warm.success and warm.method == "newton"  # on the compiled derivatives
    reference = Planner(model, **opts).solve([6.5, 3, 1, 0, 0, D(30)])  # type: ignore[arg-type]
    assert warm.cost == pytest.approx(reference.cost, rel=1e-8)
    # another process: the cache key (the serialised NLP graph) is the same there
    code = (
        "import warnings; warnings.simplefilter('error')\n"
        "from uv_casadi import build_model\nfrom uv_casadi.ocp import Planner\n"
        "p = Planner(build_model(terms='ideal'), intervals=30, t_final=15.0, substeps=2, "
        "solver='fatrop', compiled=True)\np.build()\nprint(p.compiled_library)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ), timeout=300, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == first.compiled_library
    # IPOPT asks for other derivative functions (its own library), and without an exact
    # Hessian for fewer still: a quasi-Newton planner must not load the exact one
    monkeypatch.delenv("CC")
    ipopt_opts = {**opts, "solver": "ipopt"}
    by_ipopt = Planner(model, compiled=True, **ipopt_opts)  # type: ignore[arg-type]
    assert by_ipopt.solve(target).cost == pytest.approx(interpreted.cost, rel=1e-7)
    assert by_ipopt.compiled_library not in (None, first.compiled_library)
    monkeypatch.setenv("CC", "/nonexistent/cc")
    quasi = Planner(model, compiled=True, **ipopt_opts,  # type: ignore[arg-type]
                    solver_options={"ipopt.hessian_approximation": "limited-memory"})  # fmt: skip
    with pytest.warns(CompilerWarning, match="no C compiler|could not run|failed"):
        quasi.build()
    assert quasi.compiled_library is None


def test_compiled_without_a_compiler_warns_and_solves(
    presets, tmp_path: object, monkeypatch: pytest.MonkeyPatch
) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    planner = Planner(presets["ideal"], intervals=20, t_final=15.0, substeps=1, compiled=True)
    with pytest.warns(CompilerWarning, match=r"compiled:.*interpreter"):
        result = planner.solve([4, 0, 0, 0, 0, 0])
    assert result.success and planner.compiled_library is None
