"""What a controller aims at: a pose to hold, or a planned trajectory then its end pose.

A :class:`Reference` is sampled on the controller's horizon grid
(:meth:`Reference.sample`): states by linear interpolation of the plan (angles
unwrapped, so a yaw of 179 deg then -179 deg is a 2 deg turn), thrusts held
over each of the plan's intervals; past the plan's end, its end pose at rest
with zero thrust.

In a current, a finless hull whose thrusters push along its axis can hold a
position only facing into the water (the only force it can make is along its
axis, and at rest over the ground the drag of the water passing it is along
the current); ``into_current`` makes the held heading that one, from the
current the controller estimates, once its horizontal speed exceeds
``current_threshold``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..ocp.result import PlanResult
from ..simulation.results import Trajectory
from ..validation import check_instance, check_number, check_vector

__all__ = [
    "DEFAULT_CURRENT_THRESHOLD",
    "LEARNT_CURRENT_THRESHOLD",
    "Reference",
    "allowed_pose",
    "heading_into_current",
    "unwrap_near",
]

DEFAULT_CURRENT_THRESHOLD = 0.04
"""Horizontal current speed (m/s) above which a held heading faces into the current.  In
still water a transit leaves the estimator a spurious current (a median of 10 mm/s, up to
36 mm/s on 100 random mismatched plants: ``bench_mpc.py --skip-speed --current-speed 0
--estimator-learns none``);
at 0.03 m/s (before) 9 of those 100 turned into it and missed the target's heading by
10-23 deg, at 0.04 m/s none does.  That filter reads the model's own errors (its numbers,
the thrust lag) as water and its spread does not cover them, so the threshold, not the
spread, keeps its held heading in still water: at 0.01 m/s 30 of 100 still-water plants turn
into it or miss (70 / 100 within 0.05 m and 1 deg, against 99 / 100 at 0.04; ``bench_mpc.py
--skip-speed --current-speed 0 --current-threshold 0.01``, 2026-12-25, commit 0accd15; the
plain filter's, ``default_estimator(model, learn=False)``, :func:`closed_loop`'s default
then)."""

LEARNT_CURRENT_THRESHOLD = 0.01
"""The held heading's threshold (m/s) for an estimator that learns the vehicle's numbers and
its thrust lag (``default_estimator(model)``, :func:`closed_loop`'s default; before
2026-12-25 ``default_estimator(model, estimate_thrust_lag=True,
estimate_params=mismatch_params(model))``): its model's errors are in its states, so its
spread is honest and three standard deviations decide.  Its spurious current in still
water after the transit is at most 3.5 mm/s with perfect sensors and 14.8 with the
default ones (``bench_mpc.py --skip-speed --current-speed 0``, ``--estimator-learns
numbers,lag`` its default; commit 7f4b367 and the same at effd814, the filter tuned by
``LEARNT_MODEL_ERROR`` and ``LEARNT_CURRENT_NOISE``; 9.7 and 16.7 at 0accd15),
and none of those 100 plants turns into it; in some currents of 0.013-0.04 m/s (perfect
sensors) the hull faces into water it would otherwise be pushed sideways by
(docs/mpc.md)."""

DEFAULT_TURN_RATE = 1.0
"""Rate (rad/s) at which the held heading turns from the plan's last heading to the one
facing into the current: a reference that jumps by 180 deg asks for thrusts the linearised
problem cannot give.  At 1 rad/s a half turn takes 3.1 s; at 0.5 rad/s (before) its
tail had not always settled within 1 deg 10 s after the plan's end (``bench_mpc.py
--oracle``)."""


def unwrap_near(angle: np.ndarray | float, near: np.ndarray | float) -> np.ndarray:
    """``angle`` plus the multiple of 2 pi that brings it nearest ``near`` (rad)."""
    a = np.asarray(angle, dtype=float)
    return a - 2 * np.pi * np.round((a - np.asarray(near, dtype=float)) / (2 * np.pi))


def _unwrap_scalar(angle: float, near: float) -> float:
    """:func:`unwrap_near` of two floats, in Python arithmetic: the same IEEE operations
    (``round(x, 0)`` rounds half to even as ``np.round``), without numpy's call costs."""
    return angle - 2 * np.pi * round((angle - near) / (2 * np.pi), 0)


def heading_into_current(current: np.ndarray) -> float:
    """The yaw (rad) that faces into a current (NED, m/s): the nose up-stream."""
    return float(np.arctan2(-current[1], -current[0]))


def allowed_pose(target: object, current: object, threshold: float = 0.0) -> np.ndarray:
    """The pose a finless hull can hold at ``target``'s position in a true ``current``.

    What a run is judged against (issue 19's "the heading the current
    allows"): level (roll and pitch 0) and facing into the water
    (:func:`heading_into_current`) where the current's horizontal speed
    exceeds ``threshold``; the target's own attitude in still water.  Unlike
    :meth:`Reference.held_pose`, which takes the controller's *estimate*, this
    takes the water as it is, so a controller is not judged against its own
    belief.

    Parameters
    ----------
    target : 6 floats
        [x, y, z, phi, theta, psi] (m, rad).
    current : 3 floats
        The true current (NED, m/s).
    threshold : float, optional
        Horizontal speed (m/s) from which the heading must face the current;
        default 0: in any current, since no thruster of the hull can balance
        the sideways push of water passing it at an angle.

    Returns
    -------
    numpy.ndarray, shape (6,)
    """
    pose = check_vector("target", target, 6, unit="m, rad", what="[x, y, z, phi, theta, psi]")
    c = check_vector("current", current, 3, unit="m/s", what="[north, east, down]")
    limit = check_number("threshold", threshold, unit="m/s", non_negative=True)
    if np.hypot(c[0], c[1]) > limit:
        pose[3:5] = 0.0
        pose[5] = heading_into_current(c)
    return pose


def _check_threshold(value: object) -> float | None:
    """``current_threshold`` checked: ``None`` (the estimator's) or a speed >= 0 (m/s)."""
    if value is None:
        return None
    return check_number("current_threshold", value, unit="m/s", non_negative=True)


@dataclass(frozen=True)
class Reference:
    """A reference for a controller: a planned trajectory (or none), then a pose at rest.

    Build one with :meth:`hold` or :meth:`track`.

    Attributes
    ----------
    times : numpy.ndarray, shape (n + 1,)
        The plan's times (s); a single 0 for a pure hold.
    states : numpy.ndarray, shape (n + 1, 12)
        The plan's states [eta; nu] (m, rad, m/s, rad/s), angles unwrapped.
    thrusts : numpy.ndarray, shape (n, n_thrusters)
        The plan's thrust over each interval (N).
    into_current : bool
        Past the plan, hold the heading that faces into the estimated current.
    current_threshold : float or None
        Horizontal current speed (m/s) from which ``into_current`` acts;
        ``None``: the estimator's (:func:`~uv_casadi.control.closed_loop` sets
        :func:`~uv_casadi.control.current_threshold_for` of its estimator for
        the run), :data:`DEFAULT_CURRENT_THRESHOLD` where none is known
        (:attr:`threshold`).
    turn_rate : float
        Rate (rad/s) at which the held heading turns into the current after
        the plan's end.
    """

    times: np.ndarray
    states: np.ndarray
    thrusts: np.ndarray
    into_current: bool = True
    current_threshold: float | None = None
    turn_rate: float = DEFAULT_TURN_RATE

    @classmethod
    def hold(
        cls,
        pose: object,
        n_thrusters: int = 4,
        *,
        into_current: bool = True,
        current_threshold: float | None = None,
        turn_rate: float = DEFAULT_TURN_RATE,
    ) -> Reference:
        """Hold a pose [x, y, z, phi, theta, psi] (m, rad) at rest.

        Parameters
        ----------
        pose : 6 floats
            The pose to hold (m, rad).
        n_thrusters : int, optional
            The vehicle's thruster count (default 4).
        into_current, current_threshold, turn_rate
            As the attributes.
        """
        p = check_vector("target", pose, 6, unit="m, rad", what="[x, y, z, phi, theta, psi]")
        state = np.concatenate([p, np.zeros(6)])
        threshold = _check_threshold(current_threshold)
        rate = check_number("turn_rate", turn_rate, unit="rad/s", positive=True)
        return cls(np.zeros(1), state[None, :], np.zeros((0, n_thrusters)), bool(into_current),
                   threshold, rate)  # fmt: skip

    @classmethod
    def track(
        cls,
        plan: PlanResult | Trajectory,
        *,
        into_current: bool = True,
        current_threshold: float | None = None,
        turn_rate: float = DEFAULT_TURN_RATE,
    ) -> Reference:
        """Track a plan (a :class:`~uv_casadi.ocp.PlanResult` or its trajectory), then hold its end.

        The plan's end pose is held at rest after its last time; ``into_current``,
        ``current_threshold`` and ``turn_rate`` as the attributes.
        """
        traj = plan.trajectory if isinstance(plan, PlanResult) else plan
        check_instance("plan", traj, Trajectory, "a PlanResult or a Trajectory")
        if len(traj.t) < 2:
            raise InputError("plan", "must hold states and a thrust profile (a plan's result)")
        states = np.array(traj.state, dtype=float)
        states[:, 3:6] = np.unwrap(states[:, 3:6], axis=0)
        thrusts = np.array(traj.thrust, dtype=float)[: len(traj.t) - 1]
        times = np.asarray(traj.t, dtype=float) - float(traj.t[0])
        threshold = _check_threshold(current_threshold)
        rate = check_number("turn_rate", turn_rate, unit="rad/s", positive=True)
        return cls(times, states, thrusts, bool(into_current), threshold, rate)

    @property
    def threshold(self) -> float:
        """The held heading's threshold (m/s): ``current_threshold``, or where that is
        ``None`` (the estimator's, not known here) :data:`DEFAULT_CURRENT_THRESHOLD`."""
        given = self.current_threshold
        return DEFAULT_CURRENT_THRESHOLD if given is None else float(given)

    @property
    def end_time(self) -> float:
        """When the plan ends and the hold begins (s)."""
        return float(self.times[-1])

    @property
    def end_pose(self) -> np.ndarray:
        """The pose held after the plan (m, rad), shape (6,)."""
        return self.states[-1, :6].copy()

    def held_pose(
        self, current: np.ndarray | None = None, threshold: float | None = None
    ) -> np.ndarray:
        """The pose held past the plan, its heading into ``current`` where that is strong enough.

        Strong enough: a horizontal speed above ``threshold`` (m/s), by default the
        reference's :attr:`threshold` (its ``current_threshold``, 0.04 m/s where that is
        ``None``); a controller that has decided already (its
        hysteresis, the estimate's spread) passes its decision as ``current`` (zeros for
        "not facing") with ``threshold=0``.
        """
        pose = self.end_pose
        if self.into_current and current is not None:
            c = np.asarray(current, dtype=float)
            limit = self.threshold if threshold is None else threshold
            if np.hypot(c[0], c[1]) > limit:
                pose[5] = _unwrap_scalar(heading_into_current(c), float(pose[5]))
                pose[3:5] = 0.0
        return pose

    @functools.cached_property
    def _table(self) -> Any:
        """What the fast path of :meth:`sample` reads, or ``None`` where it does not apply
        (fewer than two times, times not strictly increasing, a non-finite time, state or
        slope, more thrust rows than intervals): then the states are ``numpy.interp``'s.

        ``(rows, negative_zero, thrusts)``: per interval ``j`` of the plan, the states'
        slopes as :func:`numpy.interp` computes them, ``(f[j + 1] - f[j]) / (t[j + 1] -
        t[j])``, then ``f[j]`` (n, 24); whether a state is -0.0 (at a node numpy.interp
        returns the node's value, which ``slope * 0 + f[j]`` is but for the sign of a
        zero); the thrusts between a row of zeros before and after (n + 2, n_thrusters).
        """
        xp, fp = self.times, self.states
        if (
            xp.size < 2
            or self.thrusts.shape[0] > xp.size - 1
            or not (np.all(np.isfinite(xp)) and np.all(np.diff(xp) > 0))
            or not np.all(np.isfinite(fp))
        ):
            return None
        with np.errstate(all="ignore"):
            slopes = (fp[1:] - fp[:-1]) / (xp[1:] - xp[:-1])[:, None]
        if not np.all(np.isfinite(slopes)):
            return None
        rows = np.ascontiguousarray(np.hstack([slopes, fp[:-1]]))
        negative_zero = bool(np.any((fp == 0) & np.signbit(fp)))
        n_thr = self.thrusts.shape[1]
        thrusts = np.zeros((xp.size + 1, n_thr))
        thrusts[1 : self.thrusts.shape[0] + 1] = self.thrusts
        return rows, negative_zero, thrusts

    def _fill_held(
        self, out: np.ndarray, sel: Any, times: np.ndarray, current: np.ndarray | None,
        yaw_now: float | None, threshold: float | None = None,
    ) -> None:  # fmt: skip
        """:meth:`sample`'s rows ``out[sel]`` at ``times[sel]``, all past the plan's end: the
        held pose, its heading turning toward the one held at ``turn_rate`` (from the heading
        now when the hold has begun, else from the plan's last heading at its end)."""
        held = np.concatenate([self.held_pose(current, threshold), np.zeros(6)])
        out[sel] = held
        if yaw_now is not None:
            if self.end_time > times[0]:
                base, since = float(self.states[-1, 5]), self.end_time
            else:
                base, since = float(yaw_now), float(times[0])
            turn = _unwrap_scalar(float(held[5]), base) - base
            reach = self.turn_rate * (times[sel] - since)
            out[sel, 5] = base + np.sign(turn) * np.minimum(abs(turn), reach)

    def sample(
        self, times: np.ndarray, current: np.ndarray | None = None, yaw_now: float | None = None,
        threshold: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """States at ``times`` (m + 1,) and thrusts over the m intervals between them.

        ``current`` (NED, m/s) sets the held heading (``into_current``, above
        ``threshold`` as :meth:`held_pose`);
        ``yaw_now`` (rad), the vehicle's heading at ``times[0]``, makes the
        held heading turn from it at ``turn_rate``.

        Returns
        -------
        states : numpy.ndarray, shape (m + 1, 12)
        thrusts : numpy.ndarray, shape (m, n_thrusters)
        """
        times = np.asarray(times, dtype=float)
        after = times >= self.end_time
        any_after = bool(after.any())
        if any_after and bool(after.all()):  # the hold alone: nothing to interpolate
            held = np.empty((times.size, 12))
            self._fill_held(held, slice(None), times, current, yaw_now, threshold)
            return held, np.zeros((times.size - 1, self.thrusts.shape[1]))
        idx = np.searchsorted(self.times, times, side="right") - 1  # times[idx] <= t
        table = self._table
        if table is None:
            out = np.empty((times.size, 12))
            inside = ~after
            if inside.any():
                for j in range(12):
                    out[inside, j] = np.interp(times[inside], self.times, self.states[:, j])
        else:  # numpy.interp's formula on the 12 columns at once, to the bit
            rows, negative_zero, _ = table
            xp = self.times
            # before the plan its first state (at t = t_0, a node); past it anything
            # finite: those rows are the held pose's (below)
            tc = np.minimum(np.maximum(times, xp[0]), xp[-1])
            jc = np.minimum(np.maximum(idx, 0), xp.size - 2)
            node = xp[jc]
            at = np.take(rows, jc, axis=0)
            out = at[:, :12] * (tc - node)[:, None]
            out += at[:, 12:]
            if negative_zero:  # a node's value itself, -0.0 included
                exact = tc == node
                out[exact] = self.states[jc[exact]]
        if any_after:
            self._fill_held(out, after, times, current, yaw_now, threshold)
        if table is not None:  # row idx + 1: zeros before the plan and from its end on
            thrusts = np.take(table[2], idx[:-1] + 1, axis=0)
        else:
            thrusts = np.zeros((times.size - 1, self.thrusts.shape[1]))
            if self.thrusts.shape[0]:
                first = idx[:-1]
                ok = (first >= 0) & (first < self.thrusts.shape[0]) & ~after[:-1]
                thrusts[ok] = self.thrusts[first[ok]]
        return out, thrusts
