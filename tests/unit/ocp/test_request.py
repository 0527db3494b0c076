"""A solve's request: the start state x0, the target, obstacles and waypoints, checked."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from uv_casadi import InputError
from uv_casadi.ocp import PlanOptions, PlanRequest
from uv_casadi.ocp.request import UNSET, resolve_x0

from .ocp_checks import D

OPTIONS = PlanOptions(intervals=20, obstacles=1, waypoints=(0.5,))


def test_x0_a_pose_at_rest_or_a_full_state() -> None:
    at_rest = PlanRequest.create(OPTIONS, [1, 0, 0, 0, 0, 0], [1, 2, 3, 0, 0, 0], [[9, 9, 9, 1]],
                                 [[5, 5, 5]])  # fmt: skip
    np.testing.assert_array_equal(at_rest.x0, [1, 2, 3] + [0] * 9)
    state = np.arange(12.0) / 10
    moving = PlanRequest.create(OPTIONS, [1, 0, 0, 0, 0, 0], state, [9, 9, 9, 1], [5, 5, 5])
    np.testing.assert_array_equal(moving.x0, state)
    np.testing.assert_array_equal(moving.obstacles, [[9, 9, 9, 1]])
    np.testing.assert_array_equal(moving.waypoints, [[5, 5, 5]])
    default = PlanRequest.create(PlanOptions(), [1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(default.x0, np.zeros(12))
    assert default.obstacles.shape == (0, 4) and default.waypoints.shape == (0, 3)
    assert not default.x0.flags.writeable


def test_the_parameters_and_the_yaw_taken_towards_the_start_heading() -> None:
    request = PlanRequest.create(OPTIONS, [1, 2, 3, 0, 0, D(350)], [0, 0, 0, 0, 0, D(10)],
                                 [4, 5, 6, 1], [7, 8, 9])  # fmt: skip
    assert request.target[5] == pytest.approx(D(-10))  # 20 deg of turn, not 340
    np.testing.assert_allclose(
        request.parameters,
        np.r_[0, 0, 0, 0, 0, D(10), np.zeros(6), 1, 2, 3, 0, 0, D(-10), 4, 5, 6, 1, 7, 8, 9],
        rtol=0, atol=1e-15,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("x0", "target", "obstacles", "waypoints", "argument", "message"),
    [
        ([0, 0], [1] * 6, [9, 9, 9, 1], [5, 5, 5], "x0", "x0 must be 6 or 12 finite numbers"),
        (None, [1, 2, 3], [9, 9, 9, 1], [5, 5, 5], "target", "target must be 6 finite numbers"),
        (None, [1] * 6, [], [5, 5, 5], "obstacles",
         r"obstacles must be 4 finite numbers \(x, y, z, r\) for each of the 1 obstacles"),
        (None, [1] * 6, [9, 9, 9, -1], [5, 5, 5], "obstacles", "must have positive radii"),
        (None, [1] * 6, [9, 9, 9, 1], [], "waypoints", "waypoints must be 3 finite numbers"),
        (None, [1] * 6, [9, 9, 9, 1], [5, 5, np.inf], "waypoints", "NaN or infinite"),
    ],
)  # fmt: skip
def test_a_bad_request_is_named(
    x0: object, target: object, obstacles: object, waypoints: object, argument: str, message: str
) -> None:
    with pytest.raises(InputError, match=message) as info:
        PlanRequest.create(OPTIONS, target, x0, obstacles, waypoints)
    assert info.value.argument == argument


def test_start_is_the_deprecated_name_of_x0() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert resolve_x0([1, 2], UNSET) == [1, 2]  # x0 alone: no warning
    with pytest.deprecated_call(match="start= is deprecated"):
        assert resolve_x0(None, [3, 4]) == [3, 4]
    with pytest.raises(InputError, match="start is the old name of x0: give x0 only"):
        resolve_x0([1, 2], [3, 4])
