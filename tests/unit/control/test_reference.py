"""What a closed-loop run is judged against: :func:`uv_casadi.control.allowed_pose`."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import build_model
from uv_casadi.control import Reference, allowed_pose, heading_into_current
from uv_casadi.errors import InputError
from uv_casadi.model.vehicle import VehicleModel

TARGET = np.array([10.0, 5.0, 2.0, 0.0, 0.0, math.radians(45.0)])


@pytest.fixture(scope="module")
def model() -> VehicleModel:
    return build_model(terms="full")


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 120.0, -135.0, 180.0])
def test_in_a_current_the_allowed_heading_faces_up_stream(direction_deg: float) -> None:
    a = math.radians(direction_deg)
    current = np.array([0.2 * math.cos(a), 0.2 * math.sin(a), 0.0])
    pose = allowed_pose(TARGET, current)
    np.testing.assert_array_equal(pose[:3], TARGET[:3])
    assert pose[3] == 0.0 and pose[4] == 0.0
    # the nose points against the water: the hull's axis is anti-parallel to the current
    nose = np.array([math.cos(pose[5]), math.sin(pose[5])])
    assert nose @ current[:2] == pytest.approx(-0.2, abs=1e-12)
    assert pose[5] == pytest.approx(heading_into_current(current))


def test_in_still_water_or_below_the_threshold_the_target_is_kept() -> None:
    np.testing.assert_array_equal(allowed_pose(TARGET, [0.0, 0.0, 0.0]), TARGET)
    np.testing.assert_array_equal(allowed_pose(TARGET, [0.02, 0.0, 0.3], threshold=0.03), TARGET)
    # the default threshold is 0: even a 2 cm/s current is faced (here from the north)
    assert math.cos(allowed_pose(TARGET, [0.02, 0.0, 0.0])[5]) == pytest.approx(-1.0)


@pytest.mark.parametrize("direction_deg", [30.0, -100.0])
def test_only_the_allowed_heading_leaves_no_sideways_push(
    model: VehicleModel, direction_deg: float
) -> None:
    """At rest over the ground in a 0.2 m/s current, the four axial thrusters can cancel the
    water's force and moment only at the allowed heading: 10 deg off it, the sway acceleration
    (which no thrust changes) is not zero."""
    a = math.radians(direction_deg)
    current = (0.2 * math.cos(a), 0.2 * math.sin(a), 0.0)
    wet = model.with_params(model.params.replace(current=current)).with_kinematics("euler")
    B = np.asarray(wet.thrust_matrix, dtype=float)
    sway = {}
    for off in (0.0, math.radians(10.0)):
        pose = allowed_pose(TARGET, current)
        pose[5] += off
        state = np.concatenate([pose, np.zeros(6)])
        accel = wet.rhs(state, np.zeros(4))[6:12]
        # whatever the thrust, the sway row of B is zero: the sideways push stays
        assert np.allclose(B[1], 0.0)
        sway[off] = accel[1]
    assert abs(sway[0.0]) < 1e-12
    assert abs(sway[math.radians(10.0)]) > 1e-4


def test_bad_arguments_are_named() -> None:
    with pytest.raises(InputError, match="target"):
        allowed_pose([1.0, 2.0], [0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="current"):
        allowed_pose(TARGET, [0.1, 0.0])
    with pytest.raises(InputError, match="threshold"):
        allowed_pose(TARGET, [0.1, 0.0, 0.0], threshold=-1.0)


@pytest.mark.parametrize("rate", [0.5, 1.0])
def test_the_held_heading_turns_into_the_current_at_the_turn_rate(rate: float) -> None:
    """From the heading now, the sampled reference's yaw moves at ``turn_rate`` toward the one
    facing the current, the short way round, and stays there once reached."""
    ref = Reference.hold(TARGET, turn_rate=rate)
    assert ref.turn_rate == rate
    current = np.array([0.0, -0.2, 0.0])  # flowing west: the nose faces east (+90 deg)
    into = heading_into_current(current)
    times = np.linspace(0.0, 4.0, 41)
    states, _ = ref.sample(times, current, yaw_now=TARGET[5])
    turn = into - TARGET[5]  # 45 deg to the left of the current's face
    expected = TARGET[5] + np.sign(turn) * np.minimum(abs(turn), rate * times)
    np.testing.assert_allclose(states[:, 5], expected, rtol=0, atol=1e-12)
    assert states[-1, 5] == pytest.approx(into)


def test_hold_names_a_bad_turn_rate() -> None:
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError) as err:
            Reference.hold(TARGET, turn_rate=bad)
        assert err.value.argument == "turn_rate"


def test_a_reference_without_a_threshold_holds_the_plain_filter_s_when_driven_by_hand() -> None:
    """``current_threshold=None`` (the default) is the estimator's: closed_loop fills it in;
    driven by hand, ``threshold`` and ``held_pose`` take DEFAULT_CURRENT_THRESHOLD (0.04
    m/s), which holds for any estimator.  A given one is kept, and a bad one is named."""
    from uv_casadi.control import DEFAULT_CURRENT_THRESHOLD

    ref = Reference.hold(TARGET)
    assert ref.current_threshold is None and ref.threshold == DEFAULT_CURRENT_THRESHOLD == 0.04
    east = np.array([0.0, -1.0, 0.0])
    assert ref.held_pose(0.039 * east)[5] == TARGET[5]  # under 0.04 m/s: the target's
    assert ref.held_pose(0.041 * east)[5] == pytest.approx(heading_into_current(east))
    mine = Reference.hold(TARGET, current_threshold=0.01)
    assert mine.threshold == 0.01
    assert mine.held_pose(0.02 * east)[5] == pytest.approx(heading_into_current(east))
    for bad in (-1.0, float("nan"), "fast"):
        with pytest.raises(InputError) as err:
            Reference.hold(TARGET, current_threshold=bad)  # type: ignore[arg-type]
        assert err.value.argument == "current_threshold"
