"""What a solve returns: the plan, the verdict, and the NLP's solution behind it, public."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel
from uv_casadi.ocp import Planner, PlanResult, PlanSolution, planner_for
from uv_casadi.ocp.result import resimulation_error

from .ocp_checks import D, resimulate


@pytest.fixture(scope="module")
def planner(restoring: VehicleModel) -> Planner:
    return planner_for(restoring, intervals=20, t_final=10.0, substeps=1)


@pytest.fixture(scope="module")
def result(planner: Planner) -> PlanResult:
    return planner.solve([5, 2, 1, 0, 0, D(20)])


def test_results_carry_their_solution(
    restoring: VehicleModel, planner: Planner, result: PlanResult
) -> None:
    """The public solution is the NLP's point: it unpacks to the trajectory, its constraint
    values are the NLP's at it, and a plan of another structure is refused as a warm start."""
    solution = result.solution
    assert solution is not None
    X, U, T = planner.layout.unpack(solution.x)
    np.testing.assert_array_equal(X, result.trajectory.state)
    np.testing.assert_array_equal(U, result.trajectory.thrust[:-1])
    assert T == result.t_final == 10.0
    tr = planner.transcription
    np.testing.assert_allclose(solution.g, tr.constraints(solution.x, solution.parameters))
    assert solution.lam_g.shape == (tr.n_g,) and solution.lam_x.shape == (tr.n_w,)
    other = Planner(restoring, intervals=21, t_final=10.0, substeps=1)
    with pytest.raises(InputError, match="warm_start is a plan of another problem structure"):
        other.solve([5, 2, 1, 0, 0, D(20)], warm_start=result)
    with pytest.raises(InputError, match="warm_start must be a PlanResult"):
        planner.solve([5, 2, 1, 0, 0, D(20)], warm_start=solution)  # type: ignore[arg-type]


def test_the_solution_is_frozen_and_read_only(result: PlanResult) -> None:
    solution = result.solution
    assert isinstance(solution, PlanSolution)
    with pytest.raises(dataclasses.FrozenInstanceError):
        solution.x = np.zeros(3)  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        solution.lam_g[0] = 1.0
    np.testing.assert_allclose(solution.target, [5, 2, 1, 0, 0, D(20)])
    ints = np.arange(2)
    made = PlanSolution(x=ints, lam_g=ints, lam_x=ints, g=ints, parameters=ints, target=ints)
    assert made.x.dtype == float and not made.x.flags.writeable
    ints[0] = 5
    assert made.x[0] == 0  # a copy: the caller's array may change


def test_the_summary_and_the_metadata(result: PlanResult) -> None:
    summary = result.summary()
    assert list(summary) == ["success", "status", "iterations", "cost", "solve_time_s",
                             "max_violation", "t_final", "message", "method"]  # fmt: skip
    assert summary["success"] is True and summary["method"] == "ipopt"
    assert "solution" not in repr(result)
    meta = result.trajectory.meta
    assert meta["solver"]["method"] == "ipopt" and meta["solver"]["newton"] is None
    assert meta["planner"]["intervals"] == 20 and meta["planner"]["thrust_max"] == [40.0] * 4


def test_the_resimulation_error(restoring: VehicleModel, result: PlanResult) -> None:
    """Re-simulated 10x finer: a coarse grid of 0.5 s steps ends within centimetres."""
    pos, att = resimulation_error(restoring, result.trajectory)
    end = resimulate(restoring, result).final_state
    assert pos == pytest.approx(np.linalg.norm(end[:3] - result.trajectory.state[-1, :3]))
    assert 0 < pos < 0.05 and 0 < att < D(1)
    finer = resimulation_error(restoring, result.trajectory, factor=20)
    assert finer[0] == pytest.approx(pos, rel=0.1)  # the plan's own error dominates
