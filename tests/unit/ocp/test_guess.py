"""The solver's starting points: a path the vehicle could follow, and a plan moved over."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import VehicleModel
from uv_casadi.ocp import Planner, planner_for
from uv_casadi.ocp.guess import detour

from .ocp_checks import TARGET, D


def test_the_guess_goes_from_x0_to_the_target(restoring: VehicleModel) -> None:
    planner = Planner(restoring, intervals=20, t_final=10.0, substeps=1)
    x0 = np.r_[1.0, -1.0, 0.5, 0.0, 0.0, D(-30), 0.3, np.zeros(5)]
    guess = planner.initial_guess(x0, TARGET)
    assert guess.shape == (planner.layout.n_w,)
    X, U, T = planner.layout.unpack(guess)
    np.testing.assert_array_equal(X[0], x0)
    np.testing.assert_allclose(X[-1, :6], TARGET, atol=1e-12)
    assert T == 10.0 and np.all(U == 0.0)  # reversible thrust starts at zero
    bearing = np.arctan2(5 - (-1), 10 - 1)
    assert X[10, 5] == pytest.approx(bearing)  # mid-way it heads along the line
    assert not planner.built  # a guess needs no NLP


def test_backwards_the_guess_reverses_and_one_way_thrust_starts_inside(
    ideal: VehicleModel,
) -> None:
    behind = [-6, 0, 0, 0, 0, 0]
    reversible = Planner(ideal, intervals=10)
    X, U, _ = reversible.layout.unpack(reversible.initial_guess(None, behind))
    assert X[5, 5] == pytest.approx(0.0) and X[5, 6] < 0  # backing up, nose ahead
    one_way = Planner(ideal, intervals=10, thrust_min=0.0, thrust_max=40.0)
    X, U, _ = one_way.layout.unpack(one_way.initial_guess(None, behind))
    assert abs(X[5, 5]) == pytest.approx(np.pi) and X[5, 6] > 0  # turned round, going ahead
    np.testing.assert_array_equal(U, 2.0)  # 5 % of the 0..40 N range


def test_the_guess_goes_round_the_obstacles(restoring: VehicleModel) -> None:
    planner = Planner(restoring, intervals=40, obstacles=1)
    rock = np.array([5.0, 0.0, 0.0, 1.0])
    X, _, _ = planner.layout.unpack(planner.initial_guess(None, [10, 0, 0, 0, 0, 0], [rock]))
    kept = rock[3] + restoring.params.hull_radius + planner.clearance + 0.5
    assert np.min(np.linalg.norm(X[:, :3] - rock[:3], axis=1)) >= kept - 1e-9
    straight = planner.layout.unpack(planner.initial_guess(None, [10, 0, 0, 0, 0, 0]))[0]
    assert np.min(np.linalg.norm(straight[:, :3] - rock[:3], axis=1)) < kept  # no obstacles given
    line = np.column_stack([np.linspace(0, 10, 11), np.zeros(11), np.zeros(11)])
    moved = detour(line, np.array([10.0, 0, 0]), rock[None, :], 0.3)
    assert np.all(np.linalg.norm(moved - rock[:3], axis=1) >= 1.8 - 1e-9)
    np.testing.assert_array_equal(moved[[0, 1, -1]], line[[0, 1, -1]])  # far points stay


def test_the_shifted_guess_moves_a_plan_to_the_new_request(restoring: VehicleModel) -> None:
    planner = planner_for(restoring, intervals=20, t_final=10.0, substeps=1)
    first = planner.solve([5, 2, 1, 0, 0, D(20)])
    assert first.solution is not None
    same = planner.shifted_guess(first, planner.request([5, 2, 1, 0, 0, D(20)]))
    np.testing.assert_allclose(same, first.solution.x, rtol=0, atol=1e-12)
    x0 = [0.2, 0.1, 0.0, 0.0, 0.0, 0.0]
    moved = planner.shifted_guess(first, planner.request([6, 2, 1, 0, 0, D(25)], x0))
    X, U, _ = planner.layout.unpack(moved)
    np.testing.assert_allclose(X[0, :6], x0, atol=1e-12)
    np.testing.assert_allclose(X[-1, :6], [6, 2, 1, 0, 0, D(25)], atol=1e-6)
    np.testing.assert_array_equal(U, first.trajectory.thrust[:-1])  # thrusts unchanged


def test_initial_guess_takes_start_for_one_release(ideal: VehicleModel) -> None:
    planner = Planner(ideal, intervals=10)
    with pytest.deprecated_call(match="start="):
        old = planner.initial_guess(start=[1, 0, 0, 0, 0, 0], target=TARGET)
    np.testing.assert_array_equal(old, planner.initial_guess([1, 0, 0, 0, 0, 0], TARGET))
