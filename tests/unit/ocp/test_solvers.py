"""The NLP's solvers: IPOPT and FATROP agree, the compiled NLP and its cache, the status text."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uv_casadi import CompilationError, CompilerWarning, VehicleModel, VehicleParams
from uv_casadi.ocp import Planner, planner_for
from uv_casadi.ocp.solvers import cold_options, outcome_message, solver_status, warm_options
from uv_casadi.simulation import compiled as compiled_module

from .ocp_checks import TARGET, D


def test_fatrop_and_ipopt_find_the_same_reference_plan(restoring: VehicleModel) -> None:
    """Two solvers, one NLP (stage-wise ordered): the same optimum, state by state."""
    reference: dict[str, Any] = {"intervals": 100, "t_final": 20.0, "substeps": 1}
    by_ipopt = planner_for(restoring, **reference).solve(TARGET)  # plan()'s, if already built
    fatrop = Planner(restoring, solver="fatrop", **reference)
    by_fatrop = fatrop.solve(TARGET)
    assert fatrop.solver == "fatrop" and fatrop.nlp_solver.name() == "planner"
    assert by_ipopt.success and by_fatrop.success and by_fatrop.status == "Solve_Succeeded"
    assert by_fatrop.method == "fatrop" and by_ipopt.method == "ipopt"
    assert by_fatrop.cost == pytest.approx(258.94, abs=0.01)
    assert by_fatrop.cost == pytest.approx(by_ipopt.cost, rel=1e-7)
    assert np.allclose(by_fatrop.trajectory.state, by_ipopt.trajectory.state, atol=1e-5)
    assert np.allclose(by_fatrop.trajectory.thrust, by_ipopt.trajectory.thrust, atol=1e-4)


def test_fatrop_handles_waypoints_obstacles_and_warm_starts(restoring: VehicleModel) -> None:
    """Constraints of single stages (a waypoint, an obstacle at every stage) keep FATROP's
    stage structure; its plan meets them and agrees with IPOPT's."""
    opts: dict[str, Any] = {"intervals": 40, "t_final": 20.0, "substeps": 2, "obstacles": 1,
                            "waypoints": [0.5], "target_tolerance": (0.0, 0.0)}  # fmt: skip
    obstacle, waypoint = [[4.0, 1.0, 0.0, 1.0]], [[4.0, -1.5, 0.5]]
    target = [8, 0, 0, 0, 0, 0]
    results = {}
    planners = {}
    for solver in ("ipopt", "fatrop"):
        planners[solver] = Planner(restoring, solver=solver, **opts)
        results[solver] = planners[solver].solve(target, obstacles=obstacle, waypoints=waypoint)
        assert results[solver].success, results[solver].message
    res = results["fatrop"]
    pos = res.trajectory.state[:, :3]
    assert np.allclose(pos[20], waypoint[0], atol=1e-6)
    hull = restoring.params.hull_radius + 0.2
    assert np.min(np.linalg.norm(pos - obstacle[0][:3], axis=1)) >= 1.0 + hull - 1e-6
    assert res.cost == pytest.approx(results["ipopt"].cost, rel=1e-6)
    warm = planners["fatrop"].solve([8.5, 0.2, 0, 0, 0, 0], obstacles=obstacle,
                                    waypoints=waypoint, warm_start=res)  # fmt: skip
    assert warm.success


def test_an_unwritable_cache_is_a_compilation_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Files are written whole or not at all: a failed write is reported, nothing is left."""
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", "/proc")  # exists, and nothing can be made in it
    source = "int uv_probe(void) { return 1; }"
    with pytest.raises(CompilationError, match="cannot write the library"):
        compiled_module.build_library(source, "uv_probe", compiled_module.CFLAGS)
    assert not list(Path("/proc").glob("*uv_probe*"))
    # the last step failing (the move into place): the staged copy is removed too
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))

    def refuse(src: object, dst: object) -> None:
        raise PermissionError(f"cannot move {src} to {dst}")

    monkeypatch.setattr(compiled_module.os, "replace", refuse)
    with pytest.raises(CompilationError, match="cannot write the library"):
        compiled_module.build_library(source, "uv_probe", compiled_module.CFLAGS)
    assert list(tmp_path.iterdir()) == []


def test_compiled_nlp_is_cached_on_disk_and_agrees(
    ideal: VehicleModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The one test that compiles an NLP (the ideal model: a few seconds of gcc).  The
    compiled functions give the interpreted plan; a second planner of the same structure
    loads the library from the cache with no compiler at all, and so does a planner for
    another vehicle of that structure (the library is the structure's: the vehicle's
    numbers are parameters of the NLP), here and in another process."""
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    target = [6, 3, 1, 0, 0, D(30)]
    opts: dict[str, Any] = {"intervals": 30, "t_final": 15.0, "substeps": 2, "solver": "fatrop"}
    interpreted = Planner(ideal, **opts).solve(target)
    first = Planner(ideal, compiled=True, **opts)
    compiled = first.solve(target)
    assert first.compiled_library is not None
    assert compiled.success and interpreted.success
    assert compiled.cost == pytest.approx(interpreted.cost, rel=1e-9)
    assert np.allclose(compiled.trajectory.state, interpreted.trajectory.state, atol=1e-8)
    monkeypatch.setenv("CC", "/nonexistent/cc")  # any compilation would now fail
    second = Planner(ideal, compiled=True, **opts)
    again = second.solve(target)
    assert second.compiled_library == first.compiled_library
    assert again.cost == pytest.approx(compiled.cost, rel=1e-12)
    warm = second.solve([6.5, 3, 1, 0, 0, D(30)], warm_start=again)
    assert warm.success and warm.method == "newton"  # on the compiled derivatives
    reference = Planner(ideal, **opts).solve([6.5, 3, 1, 0, 0, D(30)])
    assert warm.cost == pytest.approx(reference.cost, rel=1e-8)
    # another vehicle of the structure: the same library, and the plan of a re-solve
    heavier = ideal.with_params(VehicleParams(mass=34.0, Iyy=4.1, Izz=4.1, thrust_max=30.0))
    other = Planner(heavier, compiled=True, **opts)
    for_heavier = other.solve(target)
    assert other.compiled_library == first.compiled_library
    re_solved = second.solve(target, params=heavier.params)
    assert for_heavier.success and for_heavier.cost > compiled.cost
    assert re_solved.cost == pytest.approx(for_heavier.cost, rel=1e-9)
    np.testing.assert_allclose(re_solved.trajectory.state, for_heavier.trajectory.state,
                               rtol=0, atol=1e-8)  # fmt: skip
    # another process, another vehicle: the cache key (the serialised NLP graph) is the
    # structure's there too
    code = (
        "import warnings; warnings.simplefilter('error')\n"
        "from uv_casadi import VehicleParams, build_model\nfrom uv_casadi.ocp import Planner\n"
        "p = Planner(build_model(VehicleParams(mass=31.0, current=(0.1, 0.0, 0.0)), "
        "terms='ideal'), intervals=30, t_final=15.0, substeps=2, solver='fatrop', "
        "compiled=True)\np.build()\nprint(p.compiled_library)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ), timeout=300, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == first.compiled_library
    # IPOPT asks for other derivative functions (its own library), and without an exact
    # Hessian for fewer still: a quasi-Newton planner must not load the exact one
    monkeypatch.delenv("CC")
    ipopt_opts = {**opts, "solver": "ipopt"}
    by_ipopt = Planner(ideal, compiled=True, **ipopt_opts)
    assert by_ipopt.solve(target).cost == pytest.approx(interpreted.cost, rel=1e-7)
    assert by_ipopt.compiled_library not in (None, first.compiled_library)
    monkeypatch.setenv("CC", "/nonexistent/cc")
    quasi = Planner(ideal, compiled=True, **ipopt_opts,
                    solver_options={"ipopt.hessian_approximation": "limited-memory"})  # fmt: skip
    with pytest.warns(CompilerWarning, match="no C compiler|could not run|failed"):
        quasi.build()
    assert quasi.compiled_library is None


def test_compiled_without_a_compiler_warns_and_solves(
    ideal: VehicleModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    planner = Planner(ideal, intervals=20, t_final=15.0, substeps=1, compiled=True)
    with pytest.warns(CompilerWarning, match=r"compiled:.*interpreter"):
        result = planner.solve([4, 0, 0, 0, 0, 0])
    assert result.success and planner.compiled_library is None and planner.compiled


def test_solver_options_and_the_users_last() -> None:
    equality = np.array([True, False])
    ipopt = cold_options("ipopt", equality, {"ipopt.max_iter": 5})
    assert ipopt["ipopt.max_iter"] == 5 and ipopt["ipopt.tol"] == 1e-8
    fatrop = cold_options("fatrop", equality, {})
    assert fatrop["equality"] == [True, False] and fatrop["structure_detection"] == "auto"
    warm = warm_options("ipopt", ipopt, {"ipopt.mu_init": 1e-3})
    assert warm["ipopt.warm_start_init_point"] == "yes" and warm["ipopt.mu_init"] == 1e-3
    assert warm_options("fatrop", fatrop, {})["fatrop.mu_init"] == 1e-3


def test_the_status_in_words() -> None:
    assert solver_status("ipopt", {"return_status": "Maximum_Iterations_Exceeded"}) == (
        "Maximum_Iterations_Exceeded"
    )
    assert solver_status("ipopt", {}) == "unknown"
    assert solver_status("fatrop", {"success": True}) == "Solve_Succeeded"
    assert solver_status("fatrop", {"success": False, "return_status": 3}) == (
        "fatrop return status 3 (unknown)"
    )
    common: dict[str, Any] = {"solver": "ipopt", "iterations": 7, "max_violation": 2e-3,
                              "newton_reason": None, "one_way_reason": ""}  # fmt: skip
    assert outcome_message(method="ipopt", status="Solve_Succeeded", success=True, **common) == (
        "converged in 7 iterations"
    )
    assert outcome_message(method="newton", status="Solve_Succeeded", success=True,
                           **common) == "Newton corrector converged in 7 steps"  # fmt: skip
    gave_up = {**common, "newton_reason": "the Newton steps diverge"}
    assert outcome_message(method="ipopt", status="Solve_Succeeded", success=True,
                           **gave_up).endswith("(after the Newton corrector gave up: the "
                                               "Newton steps diverge)")  # fmt: skip
    assert outcome_message(method="ipopt", status="Maximum_Iterations_Exceeded", success=False,
                           **common) == ("not converged: IPOPT status Maximum_Iterations_Exceeded,"
                                         " constraint violation 2.00e-03")  # fmt: skip
    one_way = {**common, "one_way_reason": "; one way"}
    assert outcome_message(method="ipopt", status="Infeasible_Problem_Detected", success=False,
                           **one_way).endswith("or blocked); one way")  # fmt: skip
