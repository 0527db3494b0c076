"""``ControlResult.hold_error_parts``: a hold's error along and across the hull, in depth
and angle by angle, against closed forms on a run built by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi.control import ControlResult, attitude_error
from uv_casadi.errors import InputError


def _result(truth: np.ndarray, held: np.ndarray) -> ControlResult:
    n = truth.shape[0]
    return ControlResult(
        t=np.linspace(0.0, 0.1 * (n - 1), n), truth=truth, current=np.zeros((n, 3)),
        estimate=truth.copy(), covariance=np.zeros((n, 12, 12)), thrust=np.zeros((n - 1, 4)),
        state_names=tuple(f"x{i}" for i in range(12)), held_pose=held,
    )  # fmt: skip


def test_an_offset_splits_along_and_across_the_compared_heading() -> None:
    """A hull 3 cm ahead, 2 cm to port and 1 cm up of a pose heading 30 deg, yawed 0.5 deg,
    pitched 0.3 deg and rolled -0.1 deg, moving at 3-4-0 cm/s at one step: each part is the
    offset in the frame of the heading, the distance their norm, the geodesic nearly theirs."""
    psi = math.radians(30.0)
    goal = np.array([4.0, -2.0, 3.0, 0.0, 0.0, psi])
    along, across, depth = 0.03, -0.02, -0.01
    d_angles = np.radians([-0.1, 0.3, 0.5])
    pose = goal.copy()
    pose[0] += along * math.cos(psi) - across * math.sin(psi)
    pose[1] += along * math.sin(psi) + across * math.cos(psi)
    pose[2] += depth
    pose[3:] += d_angles
    truth = np.zeros((21, 12))
    truth[:, :6] = pose
    truth[15, 6:9] = (0.03, 0.04, 0.0)
    res = _result(truth, np.tile(goal, (21, 1)))

    parts = res.hold_error_parts(1.0, goal)
    assert parts["along"] == pytest.approx(abs(along), abs=1e-12)
    assert parts["across"] == pytest.approx(abs(across), abs=1e-12)
    assert parts["depth"] == pytest.approx(abs(depth), abs=1e-12)
    for name, d in zip(("roll", "pitch", "yaw"), d_angles, strict=True):
        assert parts[name] == pytest.approx(abs(d), abs=1e-12)
    assert parts["speed"] == pytest.approx(0.05, abs=1e-12)
    pos, att = res.hold_error(1.0, goal)
    assert pos == pytest.approx(math.sqrt(along**2 + across**2 + depth**2), rel=1e-12)
    # small rotations near level: the geodesic is the norm of the angle differences
    assert att == pytest.approx(float(np.linalg.norm(d_angles)), rel=1e-3)
    # without a target: the held pose, here the same
    assert res.hold_error_parts(1.0) == parts
    # the window: the speed at 1.5 s is left out from 1.6 s on
    assert res.hold_error_parts(1.6, goal)["speed"] == 0.0


def test_the_heading_s_error_wraps_across_pi_and_follows_the_held_pose() -> None:
    """Yawed 179 deg against a held -179 deg is 2 deg off, and the frame turns with the pose
    held at each step: 5 cm north of a pose heading north, then of one heading east."""
    truth = np.zeros((3, 12))
    truth[:, 0] = 0.05
    truth[:, 5] = math.radians(179.0)
    held = np.zeros((3, 6))
    held[:, 5] = math.radians(-179.0)
    res = _result(truth, held)
    parts = res.hold_error_parts(0.0)
    assert parts["yaw"] == pytest.approx(math.radians(2.0), abs=1e-12)
    assert parts["along"] == pytest.approx(abs(0.05 * math.cos(math.radians(179.0))), abs=1e-12)
    assert float(attitude_error(truth[:, 3:6], held[:, 3:])[0]) == pytest.approx(
        math.radians(2.0), abs=1e-9
    )
    held[:, 5] = [0.0, 0.0, math.pi / 2]
    truth[:, 5] = held[:, 5]
    res = _result(truth, held)
    assert res.hold_error_parts(0.2) == pytest.approx(
        {"along": 0.0, "across": 0.05, "depth": 0.0, "roll": 0.0, "pitch": 0.0, "yaw": 0.0,
         "speed": 0.0}, abs=1e-12,
    )  # fmt: skip
    assert res.hold_error_parts(0.0)["along"] == pytest.approx(0.05, abs=1e-12)


def test_a_window_past_the_run_s_end_and_a_bad_target_are_named() -> None:
    res = _result(np.zeros((3, 12)), np.zeros((3, 6)))
    with pytest.raises(InputError, match="t_from"):
        res.hold_error_parts(5.0)
    with pytest.raises(InputError, match="target"):
        res.hold_error_parts(0.0, [1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="target"):
        res.hold_error_parts(0.0, [0.0, 0.0, float("nan"), 0.0, 0.0, 0.0])
