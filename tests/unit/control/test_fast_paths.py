"""The closed loop's fast paths give the plain paths' numbers to the bit.

Each fast path (numpy's per-call costs cut on the control step's hot path) is
held against the plain formula it replaces, written out here as it was:
equal arrays, the sign of every zero included.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uv_casadi.control import Reference, unwrap_near
from uv_casadi.control.reference import _unwrap_scalar


def _same(a: Any, b: Any) -> bool:
    """Equal to the bit: the same values, NaNs in the same places, zeros of the same sign."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def _sample_plain(
    ref: Reference, times: np.ndarray, current: np.ndarray | None, yaw_now: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Reference.sample` as it was: ``numpy.interp`` column by column."""
    times = np.asarray(times, dtype=float)
    n_thr = ref.thrusts.shape[1]
    held = np.concatenate([ref.held_pose(current), np.zeros(6)])
    out = np.empty((times.size, 12))
    after = times >= ref.end_time
    out[after] = held
    if np.any(after) and yaw_now is not None:
        if ref.end_time > times[0]:
            base, since = float(ref.states[-1, 5]), ref.end_time
        else:
            base, since = float(yaw_now), float(times[0])
        turn = float(unwrap_near(held[5], base)) - base
        reach = ref.turn_rate * (times[after] - since)
        out[after, 5] = base + np.sign(turn) * np.minimum(abs(turn), reach)
    inside = ~after
    if np.any(inside):
        for j in range(12):
            out[inside, j] = np.interp(times[inside], ref.times, ref.states[:, j])
    thrusts = np.zeros((times.size - 1, n_thr))
    if ref.thrusts.shape[0]:
        idx = np.searchsorted(ref.times, times[:-1], side="right") - 1
        ok = (idx >= 0) & (idx < ref.thrusts.shape[0]) & ~after[:-1]
        thrusts[ok] = ref.thrusts[idx[ok]]
    return out, thrusts


def _random_reference(rng: np.random.Generator, n: int, negative_zero: bool) -> Reference:
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.5, n - 1))])
    states = rng.normal(0.0, 3.0, (n, 12))
    states[:, 3:6] = np.cumsum(rng.normal(0.0, 1.5, (n, 3)), axis=0)  # turns past pi
    states[rng.random((n, 12)) < 0.15] = 0.0  # flat stretches: zero slopes
    if negative_zero:
        states[rng.random((n, 12)) < 0.1] = -0.0
    thrusts = rng.normal(0.0, 20.0, (n - 1, 4))
    return Reference(times, states, thrusts)


def _grids(rng: np.random.Generator, ref: Reference) -> list[np.ndarray]:
    end = ref.end_time
    nodes = ref.times
    return [
        rng.uniform(-1.0, end + 2.0, 41),  # unsorted, before, inside and past the plan
        nodes[3] + 0.2 * np.arange(41),  # a horizon grid from a node
        rng.uniform(0.0, end) + 0.2 * np.arange(41),
        np.sort(rng.choice(nodes, 30)),  # the plan's nodes themselves, repeated
        np.array([-np.inf, -1e300, -0.0, 0.0, nodes[1], end, np.nextafter(end, 0), 1e300]),
        np.array([0.5, np.nan, end + 1.0, np.inf]),
        end - 0.1 + 0.2 * np.arange(10),  # the plan ends within the horizon
        end + 0.3 + 0.2 * np.arange(10),  # the hold has begun
    ]


@pytest.mark.parametrize("negative_zero", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_fast_sample_is_the_interp_one_to_the_bit(seed: int, negative_zero: bool) -> None:
    rng = np.random.default_rng(seed)
    ref = _random_reference(rng, int(rng.integers(2, 60)), negative_zero)
    assert ref._table is not None  # the fast path is the one under test
    currents = [None, np.zeros(3), np.array([0.2, -0.1, 0.0]), np.array([-0.3, 0.01, 0.1])]
    for times in _grids(rng, ref):
        for current in currents:
            for yaw_now in (None, 0.3, float(ref.states[-1, 5]) + 7 * math.pi, -20.0):
                got = ref.sample(times, current, yaw_now)
                want = _sample_plain(ref, times, current, yaw_now)
                assert _same(got[0], want[0]) and _same(got[1], want[1])


def test_plans_outside_the_fast_path_keep_interp() -> None:
    rng = np.random.default_rng(11)
    base = _random_reference(rng, 12, False)
    repeated = base.times.copy()
    repeated[5] = repeated[4]  # a repeated time: numpy.interp's own handling
    nan_state = base.states.copy()
    nan_state[7, 2] = np.nan
    cases = [
        Reference(repeated, base.states, base.thrusts),
        Reference(base.times, nan_state, base.thrusts),
        Reference.hold([1.0, 2.0, 3.0, 0.1, 0.0, 3.0]),
    ]
    for ref in cases:
        assert ref._table is None
        for times in _grids(rng, base):
            for current in (None, np.array([0.2, 0.2, 0.0])):
                got = ref.sample(times, current, 0.5)
                want = _sample_plain(ref, times, current, 0.5)
                assert _same(got[0], want[0]) and _same(got[1], want[1])


def test_unwrap_of_floats_is_unwrap_near_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    two_pi = 2 * np.pi
    angles = np.concatenate([rng.uniform(-50, 50, 2000), [0.0, -0.0, np.pi, -np.pi, 1e17]])
    nears = np.concatenate([rng.uniform(-50, 50, 2000), [np.pi, -np.pi, 0.0, -0.0, 3.0]])
    # half-turn ties, where the rounding of (a - near) / 2 pi must go to the even turn
    ties = np.array([(k + 0.5) * two_pi for k in range(-6, 6)])
    angles = np.concatenate([angles, ties, [np.nan, np.inf, 1.0]])
    nears = np.concatenate([nears, np.zeros(ties.size), [0.0, 0.0, np.nan]])
    with np.errstate(invalid="ignore"):  # the non-finite ones
        want = [unwrap_near(a, b) for a, b in zip(angles, nears, strict=True)]
    for a, b, w in zip(angles, nears, want, strict=True):
        assert _same(np.float64(_unwrap_scalar(float(a), float(b))), w)
    halves = np.arange(-20, 21) + 0.5
    for x in halves:  # round(x, 0) is numpy's round half to even
        assert _same(np.float64(round(float(x), 0)), np.round(x))
