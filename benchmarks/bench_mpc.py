"""NMPC in closed loop: speed per control step against a plain Opti controller, and a Monte Carlo.

**Speed.** The ``full`` model, 40 intervals over 8 s, 2 RK4 sub-steps per
interval, control period 0.1 s (and, for this package's controller, 0.2 s:
one interval of the horizon, the natural period of the real-time iteration;
``--periods``), tracking the plan to (10, 5, 2) m, yaw 45 deg, on a plant
unlike the model (``draw_plant`` seed 1), perfect sensors:

* this package's :class:`uv_casadi.control.NonlinearMPC`, real-time
  iteration (``rti``) and full re-solves (``sqp``, at most 10 iterations);
* the same controller written plainly with CasADi ``Opti`` and IPOPT
  (``expand``, the same quadratic tracking objective and weights, |f| <= 40
  N, warm-started from the shifted previous solution), as a user would.

The rows ``rti`` and ``sqp`` run with closed_loop's default estimator, which learns the
plant's numbers and its thrust lag (until 2026-12-25, commit effd814, the plain filter, and
this row was ``rti, numbers and lag learnt``); a row ``rti, the plain filter`` runs the
real-time iteration with the filter that learns neither, a row ``rti, the lag learnt`` with
the one that learns the lag alone.

Per step: the first step, the median and the 99th percentile of the
controller's wall time, and the ratio of the plain controller's median to
each; and the closed loop's speed against real time (simulated seconds per
wall second, plant and estimator included).  A warm-up run of 1 s comes
first: the process's first closed loop generates and loads the plant's and
the estimator's C (about half a second, once per process), which is printed
on its own and not charged to the first row.

``--across-rounds N``: the NMPC's sway weight (``DEFAULT_WEIGHTS["across"]``) off and on,
N rounds of a 20 s closed loop each, interleaved: its cost per step as a ratio.

**Monte Carlo.** ``--runs`` random plants (drag, added mass, lift, CB height
+-20 %, gains +-5 %, 0.1 s lag) in a horizontal current of up to 0.3 m/s from
a uniform direction, unknown to the controller (seeded: run ``i`` draws
with seed ``i``); each 40 s, errors over 30-40 s against the pose the true
current allows (:func:`uv_casadi.control.allowed_pose`: the target's position,
level, facing into the water in any current).  The controller tracks a plan
of ``--plan-time`` s (default 10: arriving at 10 s leaves 20 s for the turn
into the current and the slow sideways settling of a hull with no sideways
force before the errors are taken; with the 20 s plan of the speed rows,
fewer runs settle in time).  A run succeeds within 0.05 m
and 1 deg with perfect sensors (0.2 m and 3 deg with ``--sensors default``).
For comparison the success against the pose the controller itself holds
(the heading into the current it *estimates*) is printed too.  ``--oracle``
gives the controller the true current instead of the estimator's (its
heading into it in any current): what the controller does with the water
known, the ceiling an estimator could reach.  Beside the success, the runs within the
tolerances of the allowed pose *or of the target's own* are counted: a hull that holds the
target's position at the target's heading in a current weak enough to let it (a diagnostic,
not the issue's criterion, which asks for the heading into any current).  Each miss is
printed axis by axis
(:meth:`uv_casadi.control.ControlResult.hold_error_parts`: along and across the allowed
heading, depth, roll, pitch, yaw, and the hull's largest speed, which shows a hold that
oscillates).  Where the misses come from:
``--differences drag,lag`` keeps only those of the plant's differences from the
model (``none``: the current alone; the same seeds, so the same currents);
``--estimator-knows numbers,lag`` tells the estimator the plant's numbers
(drag, added mass, lift, CB height, gains) and its thrust lag;
``--estimator-learns numbers,lag`` (the default: closed_loop's estimator) has it
estimate the plant's numbers (as factors, :func:`uv_casadi.control.mismatch_params`; the
controller takes them too) and/or its lag as it goes (``lag``: the lag alone; ``none``:
the plain filter, which reads the model's errors as water); ``--current-speed
0`` draws the plants in still water (the issue's first case, at random).  Per
band of currents the script prints how far the estimated current ends from the
true one, beside what facing within the tolerance of the water needs: the
current's speed times tan(1 deg) across it.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_mpc.py`` (``--quick``:
fewer steps of the plain controller and 10 Monte Carlo runs; ``--runs N``;
``--periods 0.1,0.2``: this package's control periods (s), the default;
``--speed-only``: the speed table alone, no Monte Carlo; ``--rounds R``: after it, R
rounds of the closed loop with the learning and the plain estimator in turn, and each
round's ratio, which a shared machine's load moves less than either; ``--skip-speed``: the
Monte Carlo alone; ``--plan-time S``: the Monte Carlo's plan, 10 s by default;
``--current-speed``, ``--differences``, ``--estimator-knows``,
``--estimator-learns`` as above; ``--current-threshold S``: the held heading's speed
threshold, default the estimator's (``LEARNT_CURRENT_THRESHOLD`` learning numbers and lag,
``DEFAULT_CURRENT_THRESHOLD`` otherwise); ``--sea``: the plants with the default random
disturbance the estimator assumes, calm otherwise; ``--attitude-scale K``: the
controller's attitude weights ``DEFAULT_WEIGHTS["attitude"]`` times K, the position's
kept, to measure how the hold trades one against the other; ``--position-scale K`` the same
for the position's; ``--horizon S`` and ``--intervals N``: the Monte Carlo's controller's
horizon, ``MpcOptions``' 40 intervals over 8 s by default, the speed rows' always).
One BLAS thread: the controller's matrices are small, and a second thread
only contends with the plant on a 2-core machine.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import time
from typing import Any

import casadi as ca
import numpy as np

from uv_casadi import build_model
from uv_casadi.closedloop import DEFAULT_DISTURBANCE
from uv_casadi.control import (
    DEFAULT_WEIGHTS,
    Mismatch,
    NonlinearMPC,
    Reference,
    allowed_pose,
    closed_loop,
    current_threshold_for,
    default_estimator,
    draw_plant,
    mismatch_params,
)
from uv_casadi.ocp import Planner

TARGET = np.array([10.0, 5.0, 2.0, 0.0, 0.0, math.radians(45.0)])
CALM = (0.0,) * 6


class PlainOptiMPC:
    """The tracking NMPC written plainly: Opti, RK4 by hand, IPOPT, warm start by shifting."""

    def __init__(self, model: Any, reference: Reference, N: int = 40, horizon: float = 8.0,
                 substeps: int = 2) -> None:  # fmt: skip
        euler = model.with_kinematics("euler")
        f = euler.dynamics
        self.reference, self.N, self.h = reference, N, horizon / N
        opti = ca.Opti()
        X = opti.variable(12, N + 1)
        U = opti.variable(4, N)
        x0 = opti.parameter(12)
        R = opti.parameter(12, N + 1)
        u_prev = opti.parameter(4)
        q = np.concatenate([DEFAULT_WEIGHTS[k] for k in ("position", "attitude", "velocity",
                                                        "rate")])  # fmt: skip
        r, s = DEFAULT_WEIGHTS["thrust"][0], DEFAULT_WEIGHTS["thrust_rate"][0]
        cost: Any = 0
        opti.subject_to(X[:, 0] == x0)
        dt = self.h / substeps
        for k in range(N):
            xk = X[:, k]
            for _ in range(substeps):
                k1 = f(xk, U[:, k])
                k2 = f(xk + dt / 2 * k1, U[:, k])
                k3 = f(xk + dt / 2 * k2, U[:, k])
                k4 = f(xk + dt * k3, U[:, k])
                xk = xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            opti.subject_to(X[:, k + 1] == xk)
            e = X[:, k + 1] - R[:, k + 1]
            w = q * (10.0 if k == N - 1 else 1.0)
            cost += ca.sumsqr(ca.sqrt(w) * e) + r * ca.sumsqr(U[:, k])
            du = U[:, k] - (u_prev if k == 0 else U[:, k - 1])
            cost += s * ca.sumsqr(du)
        opti.minimize(cost)
        opti.subject_to(opti.bounded(-40, ca.vec(U), 40))
        opti.solver("ipopt", {"expand": True, "print_time": False},
                    {"print_level": 0, "sb": "yes"})  # fmt: skip
        self.opti, self.X, self.U, self.x0, self.R, self.u_prev = opti, X, U, x0, R, u_prev
        self.sol: Any = None
        self.thrust_min, self.thrust_max = -40 * np.ones(4), 40 * np.ones(4)
        self.last = np.zeros(4)

    def reset(self, thrust0: Any = None) -> None:
        self.sol, self.last = None, np.zeros(4)

    def control(self, t: float, x_hat: np.ndarray, current: Any = None) -> Any:
        wall0 = time.perf_counter()
        grid = t + self.h * np.arange(self.N + 1)
        ref, _ = self.reference.sample(grid)
        ref[:, 5] += 2 * np.pi * np.round((x_hat[5] - ref[0, 5]) / (2 * np.pi))
        opti = self.opti
        opti.set_value(self.x0, x_hat)
        opti.set_value(self.R, ref.T)
        opti.set_value(self.u_prev, self.last)
        if self.sol is not None:  # warm start: the previous solution shifted by one interval
            Xp, Up = self.sol.value(self.X), self.sol.value(self.U)
            opti.set_initial(self.X, np.hstack([Xp[:, 1:], Xp[:, -1:]]))
            opti.set_initial(self.U, np.hstack([Up[:, 1:], Up[:, -1:]]))
        else:
            opti.set_initial(self.X, np.tile(x_hat[:, None], (1, self.N + 1)))
        try:
            self.sol = opti.solve()
            u = np.clip(self.sol.value(self.U)[:, 0], -40, 40)
        except RuntimeError:
            u = self.last
        self.last = u
        return time.perf_counter() - wall0, u


def time_plain(model: Any, plan: Any, steps: int) -> dict[str, float]:
    """The plain controller on the same closed loop, for ``steps`` control steps."""
    from uv_casadi.closedloop import ExtendedKalmanFilter, run_closed_loop

    ctl = PlainOptiMPC(model, Reference.track(plan))
    plant, _ = draw_plant(model.params, 1, Mismatch(), disturbance=CALM)
    ekf = ExtendedKalmanFilter(model)
    times: list[float] = []

    def law(t: float, est: np.ndarray) -> np.ndarray:
        wall, u = ctl.control(t, ekf.estimate)
        times.append(wall)
        return u

    wall0 = time.perf_counter()
    run_closed_loop(plant, "perfect", ekf, law, steps * 0.1, period=0.1, seed=1)
    wall = time.perf_counter() - wall0
    st = np.array(times)
    return {"first": st[0], "median": float(np.median(st[1:])),
            "p99": float(np.percentile(st[1:], 99)), "realtime": steps * 0.1 / wall}  # fmt: skip


def warm_up(model: Any, plan: Any, period: float) -> float:
    """Wall time (s) of a 1 s closed loop: the process's first builds the plant's and the
    estimator's kernels (their C generated, compiled or loaded from the disk cache); then
    1 s more with each estimator that learns (the lag; the numbers and the lag), whose
    kernels are their own."""
    wall0 = time.perf_counter()
    for learns in ((), ("lag",), LEARNS):
        mpc = NonlinearMPC(model, Reference.track(plan))
        plant, _ = draw_plant(model.params, 1, Mismatch(), disturbance=CALM)
        ekf = learning_estimator(model, learns)
        closed_loop(mpc, plant, sensors="perfect", t_final=1.0, seed=1, period=period,
                    estimator=ekf)  # fmt: skip
    return time.perf_counter() - wall0


def time_package(
    model: Any, plan: Any, method: str, t_final: float, period: float = 0.1,
    learns: tuple[str, ...] = ("numbers", "lag"), weights: dict[str, Any] | None = None,
) -> dict[str, float]:  # fmt: skip
    mpc = NonlinearMPC(model, Reference.track(plan), method=method, weights=weights or {})
    plant, _ = draw_plant(model.params, 1, Mismatch(), disturbance=CALM)
    ekf = learning_estimator(model, learns)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    res = closed_loop(mpc, plant, sensors="perfect", t_final=t_final, seed=1, period=period,
                      estimator=ekf)  # fmt: skip
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    st = res.solve_time
    return {"first": st[0], "median": float(np.median(st[1:])),
            "p99": float(np.percentile(st[1:], 99)), "realtime": t_final / wall,
            "cpu_realtime": t_final / cpu, "feedback": float(np.median(res.feedback_time[1:])),
            "flagged": res.n_flagged}  # fmt: skip


def interleaved(model: Any, plan: Any, period: float, rounds: int) -> None:
    """``--rounds``: the ``rti`` closed loop with the learning and the plain estimator, in
    turn, ``rounds`` times; each speed, the medians and each round's ratio printed."""
    speeds: dict[tuple[str, ...], list[float]] = {LEARNS: [], (): []}
    for _ in range(rounds):
        for learns in speeds:
            speeds[learns].append(time_package(model, plan, "rti", 40.0, period,
                                               learns=learns)["realtime"])  # fmt: skip
    learnt, plain = (np.array(speeds[k]) for k in (LEARNS, ()))
    print(f"\n{rounds} rounds at {period:g} s, the closed loop vs real time, interleaved:")
    print(f"  learning (default): {' '.join(f'{v:.1f}' for v in learnt)}; median "
          f"{np.median(learnt):.1f}x")  # fmt: skip
    print(f"  plain filter:       {' '.join(f'{v:.1f}' for v in plain)}; median "
          f"{np.median(plain):.1f}x")  # fmt: skip
    ratio = learnt / plain
    print(f"  learning / plain per round: {' '.join(f'{v:.2f}' for v in ratio)}; median "
          f"{np.median(ratio):.2f}")  # fmt: skip


def across_interleaved(model: Any, plan: Any, period: float, rounds: int) -> None:
    """``--across-rounds``: what the sway's own weight costs a step.  The 20 s closed loop of
    the speed rows (plant 1, perfect sensors, the default estimator) with ``across`` 0 and
    the default, in turn, ``rounds`` times, for ``rti`` and ``sqp``: each round's median
    step, and the ratio per round (default / none)."""
    print(f"\n{rounds} rounds at {period:g} s, median step (ms) without the across weight "
          "and with it (the default), interleaved:")  # fmt: skip
    for method in ("rti", "sqp"):
        got: dict[str, list[float]] = {"none": [], "default": []}
        for _ in range(rounds):
            for key, weights in (("none", {"across": 0.0}), ("default", None)):
                row = time_package(model, plan, method, 20.0, period, weights=weights)
                got[key].append(1e3 * row["median"])
        none, default = np.array(got["none"]), np.array(got["default"])
        print(f"  {method}: none {' '.join(f'{v:.3f}' for v in none)}; "
              f"default {' '.join(f'{v:.3f}' for v in default)}; default / none per round "
              f"{' '.join(f'{v:.2f}' for v in default / none)}, median "
              f"{np.median(default / none):.2f}")  # fmt: skip


class KnownCurrent:
    """A controller told the true current (``--oracle``), with no doubt about it."""

    def __init__(self, inner: NonlinearMPC, current: np.ndarray) -> None:
        self.inner, self.current = inner, np.asarray(current, dtype=float)

    def __getattr__(self, name: str) -> Any:  # set_params, params, describe: the inner's
        return getattr(self.inner, name)

    @property
    def reference(self) -> Any:
        return self.inner.reference

    @reference.setter
    def reference(self, value: Any) -> None:  # closed_loop's threshold reaches the NMPC
        self.inner.reference = value

    def control(self, t: float, x_hat: Any, current: Any = None, current_std: Any = None) -> Any:
        return self.inner.control(t, x_hat, self.current, np.zeros(3))


LEARNS = ("numbers", "lag")
"""What the estimator learns by default (``--estimator-learns``): closed_loop's default."""

DIFFERENCES = ("drag", "added_mass", "lift", "cb_height", "thrust_gain", "lag")
"""The plant's differences from the model that ``--differences`` switches (Mismatch's fields)."""


def mismatch_of(current_speed: float, differences: tuple[str, ...]) -> Mismatch:
    """The Monte Carlo's spreads with only ``differences`` on (the others zero: the draws keep
    their seeds, so run ``i`` meets the same current and the same factors of those on)."""
    full = Mismatch(current_speed=current_speed)
    spreads = {k: getattr(full, k) if k in differences else 0.0 for k in DIFFERENCES}
    return Mismatch(current_speed=current_speed, **spreads)


LEARNT = (
    ("drag", "hydrodynamics.cd_axial"),
    ("added_mass", "hydrodynamics.added_mass"),
    ("lift", "hydrodynamics.cl_body"),
    ("cb_height", "hydrostatics.r_b[2]"),
)
"""Of the factors the estimator learns (``--estimator-learns numbers``), those printed against
the drawn ones: (draw_plant's key, the parameter's name)."""


def learning_estimator(model: Any, learns: tuple[str, ...], lag: float | None = None) -> Any:
    """The default estimator of ``model`` told the lag ``lag`` and learning ``learns`` (of
    ``numbers``, ``lag``; both: closed_loop's default, none: the plain filter)."""
    return default_estimator(
        model, learn=False, thrust_time_constant=lag, estimate_thrust_lag="lag" in learns,
        estimate_params=mismatch_params(model) if "numbers" in learns else None,
    )  # fmt: skip


def estimator_for(
    model: Any, plant: Any, knows: tuple[str, ...], learns: tuple[str, ...] = ()
) -> Any:
    """The closed loop's estimator, told ``knows`` of the plant: ``numbers`` (its drag, added
    mass, lift, CB height and thrust gains: the filter's model is the plant's), ``lag`` (its
    thrust time constant); ``learns``: it estimates the thrust lag (``lag``, from the prior
    ``DEFAULT_THRUST_LAG_PRIOR``, 0.05 s) and/or the numbers (``numbers``)."""
    from uv_casadi.model.params import VehicleParams
    from uv_casadi.model.vector import parameter_layout

    emodel = model
    if "numbers" in knows:
        p = plant.params.to_vector().copy()
        layout = parameter_layout(model.n_thrusters)
        p[layout.entry("thrusters.gain").slice] = np.asarray(plant.thrust_gain, dtype=float)
        emodel = build_model(VehicleParams.from_vector(p, like=plant.params), terms="full")
    lag = plant.time_constant if "lag" in knows else None
    return learning_estimator(emodel, learns, lag)


def monte_carlo(model: Any, plan: Any, runs: int, sensors: str, oracle: bool = False,
                current_speed: float = 0.3, differences: tuple[str, ...] = DIFFERENCES,
                knows: tuple[str, ...] = (), learns: tuple[str, ...] = LEARNS,
                threshold: float | None = None, sea: bool = False,
                attitude_scale: float = 1.0, position_scale: float = 1.0,
                horizon: float | None = None, intervals: int | None = None,
                across: float | None = None) -> None:  # fmt: skip
    tol = (0.05, 1.0) if sensors == "perfect" else (0.2, 3.0)
    weights = {
        "attitude": tuple(attitude_scale * w for w in DEFAULT_WEIGHTS["attitude"]),
        "position": tuple(position_scale * w for w in DEFAULT_WEIGHTS["position"]),
    }
    if across is not None:
        weights["across"] = (across,)
    grid: dict[str, Any] = {}  # the controller's horizon: MpcOptions' unless given
    if horizon is not None:
        grid["horizon"] = horizon
    if intervals is not None:
        grid["intervals"] = intervals
    disturbance = DEFAULT_DISTURBANCE if sea else CALM
    if threshold is None:  # the estimator's (current_threshold_for): the plants' alike
        threshold = current_threshold_for(learning_estimator(model, learns))
    rows = []
    parts: list[dict[str, float]] = []
    taus: list[float] = []
    factor_errors: list[list[float]] = []
    wall0 = time.perf_counter()
    mismatch = mismatch_of(current_speed, differences)
    for i in range(runs):
        plant, drawn = draw_plant(model.params, i, mismatch, disturbance=disturbance)
        current = np.asarray(drawn["current"], dtype=float)
        ref = Reference.track(plan, current_threshold=0.0 if oracle else threshold)
        mpc: Any = NonlinearMPC(model, ref, weights=weights, **grid)
        if oracle:
            mpc = KnownCurrent(mpc, current)
        ekf = estimator_for(model, plant, knows, learns)
        res = closed_loop(mpc, plant, sensors=sensors, t_final=40.0, seed=i, estimator=ekf)
        if "lag" in learns:
            taus.append(res.meta["estimator"]["thrust_time_constant_estimate"])
        if "numbers" in learns:
            got = res.meta["estimator"]["param_factors_estimate"]
            factor_errors.append([got[name] - drawn[key] for key, name in LEARNT])
        allowed = allowed_pose(TARGET, current)
        pos, att = res.hold_error(30.0, allowed)
        parts.append(res.hold_error_parts(30.0, allowed))
        _, att_held = res.hold_error(30.0)
        pos_target, att_target = res.hold_error(30.0, TARGET)
        speed = float(np.hypot(*current[:2]))
        deg, deg_held = math.degrees(att), math.degrees(att_held)
        miss = float(np.hypot(*(res.estimate[-1, 12:14] - current[:2])))
        rows.append((i, speed, pos, deg, res.n_flagged, deg_held, miss, pos_target,
                     math.degrees(att_target)))  # fmt: skip
        print(f"  run {i:3d}: current {speed:.3f} m/s, hold {pos:.3f} m {deg:.2f} deg "
              f"(from the held pose {deg_held:.2f} deg), flagged {res.n_flagged}, "
              f"estimated current off by {1e3 * miss:.1f} mm/s at the end", flush=True)  # fmt: skip
    arr = np.array(rows)
    ok = (arr[:, 2] <= tol[0]) & (arr[:, 3] <= tol[1])
    ok_pos = arr[:, 2] <= tol[0]
    ok_held = ok_pos & (arr[:, 5] <= tol[1])
    # a weak current may let the hull hold the target's own pose (its heading, not the water's)
    ok_target = (arr[:, 7] <= tol[0]) & (arr[:, 8] <= tol[1])
    who = "the true current told to the controller" if oracle else "the estimator's current"
    if not oracle:
        who += f" (the held heading's threshold {threshold:g} m/s)"
    if knows:
        who += f", the estimator told the plant's {' and '.join(knows)}"
    if learns:
        who += f", the estimator learning the plant's {' and '.join(learns)}"
    diffs = ", ".join(differences) if differences else "none"
    if sea:
        diffs += ", the plant's random disturbance (DEFAULT_DISTURBANCE, the estimator's own)"
    if attitude_scale != 1.0:
        diffs += f"; the controller's attitude weights x {attitude_scale:g}"
    if position_scale != 1.0:
        diffs += f"; the controller's position weights x {position_scale:g}"
    if across is not None:
        diffs += f"; the controller's across weight {across:g}"
    if grid:
        diffs += "; the controller's " + ", ".join(f"{k} {v:g}" for k, v in grid.items())
    print(f"\nMonte Carlo, {runs} plants, sensors {sensors}, {who}, currents up to "
          f"{current_speed:g} m/s, the plant's differences from the model: {diffs}, "
          f"{time.perf_counter() - wall0:.0f} s:")  # fmt: skip
    share = 100 * ok.mean()
    print(f"  success (<= {tol[0]} m and {tol[1]} deg from the allowed pose): {ok.sum()}/{runs} "
          f"({share:.0f} %)")  # fmt: skip
    print(f"  position alone within {tol[0]} m: {ok_pos.sum()}/{runs}")
    if current_speed > 0:
        print(f"  within {tol[0]} m and {tol[1]} deg of the allowed pose or of the target's own "
              f"(held at the target's heading, the water weak enough to let it): "
              f"{(ok | ok_target).sum()}/{runs}")  # fmt: skip
    print(f"  within {tol[0]} m and {tol[1]} deg of the pose the controller held: "
          f"{ok_held.sum()}/{runs}")  # fmt: skip
    print(
        f"  worst position {arr[:, 2].max():.3f} m (run {int(arr[arr[:, 2].argmax(), 0])}), "
        f"worst attitude {arr[:, 3].max():.2f} deg (run {int(arr[arr[:, 3].argmax(), 0])})"
    )
    print(f"  median position {np.median(arr[:, 2]):.3f} m (90th percentile "
          f"{np.percentile(arr[:, 2], 90):.3f}), median attitude {np.median(arr[:, 3]):.2f} deg "
          f"(90th percentile {np.percentile(arr[:, 3], 90):.2f})")  # fmt: skip
    if current_speed == 0:
        print(f"  still water: the estimated current ends at a median "
              f"{1e3 * np.median(arr[:, 6]):.1f} mm/s (largest {1e3 * arr[:, 6].max():.1f}), "
              f"which the held heading turns into above "
              f"max({1e3 * threshold:g} mm/s, 3 sd)")  # fmt: skip
    for lo, hi in ((0.0, 0.03), (0.03, 0.1), (0.1, 0.3)):
        sel = (arr[:, 1] >= lo) & (arr[:, 1] < hi + 1e-12 * (hi == 0.3))
        if sel.any() and current_speed > 0:
            # facing within tol[1] of the water needs the current's cross part known
            # to its speed times tan(tol[1])
            need = np.median(arr[sel, 1]) * math.tan(math.radians(tol[1]))
            print(
                f"  current {lo:.2f}-{hi:.2f} m/s: {ok[sel].sum()}/{sel.sum()} succeed, "
                f"median {np.median(arr[sel, 2]):.3f} m {np.median(arr[sel, 3]):.2f} deg; "
                f"the estimated current ends a median {1e3 * np.median(arr[sel, 6]):.1f} mm/s "
                f"off, where facing within {tol[1]:g} deg of the median current needs it "
                f"within {1e3 * need:.1f} mm/s across"
            )
    if factor_errors:
        err = np.abs(np.array(factor_errors))
        print("  the learnt factors at the end, off the plant's (median, largest): " + ", ".join(
            f"{key} {np.median(err[:, j]):.3f}, {err[:, j].max():.3f}"
            for j, (key, _) in enumerate(LEARNT)))  # fmt: skip
    if taus:
        print(f"  the estimated thrust lag at the end: median {np.median(taus):.4f} s, "
              f"{min(taus):.4f}-{max(taus):.4f} s")  # fmt: skip
    print(f"  flagged steps in all: {int(arr[:, 4].sum())}")
    misses = np.flatnonzero(~ok)
    if misses.size:
        print("  the misses axis by axis over 30-40 s (largest; along and across the allowed "
              "heading; the hull's largest speed):")  # fmt: skip
        for j in misses:
            part = parts[j]
            cm = {k: 100 * part[k] for k in ("along", "across", "depth")}
            ang = {k: math.degrees(part[k]) for k in ("roll", "pitch", "yaw")}
            print(f"    run {int(arr[j, 0]):3d} ({arr[j, 1]:.3f} m/s): along {cm['along']:.1f}, "
                  f"across {cm['across']:.1f}, depth {cm['depth']:.1f} cm; roll "
                  f"{ang['roll']:.2f}, pitch {ang['pitch']:.2f}, yaw {ang['yaw']:.2f} deg; "
                  f"speed {1e3 * part['speed']:.0f} mm/s")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--runs", type=int, default=None)
    ap.add_argument("--sensors", default="perfect")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--sea", action="store_true",
                    help="the Monte Carlo's plants with the default random disturbance "
                         "(DEFAULT_DISTURBANCE, the estimator's sea); default calm")  # fmt: skip
    ap.add_argument("--periods", default="0.1,0.2",
                    help="control periods (s) of this package's controller, comma-separated "
                         "(the rows of the first are named rti, sqp; the plain controller "
                         "always runs at 0.1 s)")  # fmt: skip
    ap.add_argument("--speed-only", action="store_true", help="no Monte Carlo (as --runs 0)")
    ap.add_argument("--rounds", type=int, default=0,
                    help="after the speed table, this many rounds of the closed loop at the "
                         "first period with the default (learning) estimator then the plain "
                         "filter, interleaved: each round's speeds, their medians and the "
                         "ratio per round (a shared machine's load moves both alike)")  # fmt: skip
    ap.add_argument("--across-rounds", type=int, default=0,
                    help="after the speed table, this many rounds of the 20 s closed loop "
                         "with the NMPC's across weight off and on (the default), "
                         "interleaved, for rti and sqp: each round's median step and their "
                         "ratio")  # fmt: skip
    ap.add_argument("--oracle", action="store_true",
                    help="Monte Carlo with the true current told to the controller")  # fmt: skip
    ap.add_argument("--current-speed", type=float, default=0.3,
                    help="the Monte Carlo's largest current (m/s; default 0.3; 0: still water, "
                         "the issue's first case drawn at random)")  # fmt: skip
    ap.add_argument("--differences", default="all",
                    help="the plant's differences from the model that are on, comma-separated "
                         f"of {', '.join(DIFFERENCES)}; 'all' (default) or 'none' (the "
                         "current alone)")  # fmt: skip
    ap.add_argument("--estimator-knows", default="",
                    help="what the estimator is told of each plant, comma-separated: numbers "
                         "(its drag, added mass, lift, CB height, gains), lag (its thrust "
                         "time constant); default nothing")  # fmt: skip
    ap.add_argument("--estimator-learns", default="numbers,lag",
                    help="what the estimator learns of each plant as it goes, comma-separated: "
                         "numbers (factors on its drag, added mass, lift, CB height and gains, "
                         "mismatch_params(); the controller takes them too), lag (its thrust "
                         "time constant), or none (the plain filter); default numbers,lag "
                         "(closed_loop's default estimator)")  # fmt: skip
    ap.add_argument("--current-threshold", type=float,
                    help="the held heading's speed threshold (m/s) of the Monte Carlo's "
                         "controller (default the estimator's: LEARNT_CURRENT_THRESHOLD "
                         "learning numbers,lag, else DEFAULT_CURRENT_THRESHOLD)")  # fmt: skip
    ap.add_argument("--attitude-scale", type=float, default=1.0,
                    help="the Monte Carlo's controller with its attitude weights "
                         "(DEFAULT_WEIGHTS) times this factor, the position's kept "
                         "(default 1)")  # fmt: skip
    ap.add_argument("--position-scale", type=float, default=1.0,
                    help="the Monte Carlo's controller with its position weights times this "
                         "factor (default 1)")  # fmt: skip
    ap.add_argument("--across", type=float, default=None,
                    help="the Monte Carlo's controller's across weight (1/m^2; default "
                         "DEFAULT_WEIGHTS', 27000; 0: the sway weighed as the rest, the "
                         "controller before 2026-12-25)")  # fmt: skip
    ap.add_argument("--horizon", type=float, default=None,
                    help="the Monte Carlo's controller's horizon (s; default MpcOptions', "
                         "8; the speed rows keep 40 intervals over 8 s)")  # fmt: skip
    ap.add_argument("--intervals", type=int, default=None,
                    help="the Monte Carlo's controller's intervals over its horizon (default "
                         "MpcOptions', 40)")  # fmt: skip
    ap.add_argument("--plan-time", type=float, default=10.0,
                    help="length (s) of the Monte Carlo's plan to the target (default 10; "
                         "the speed rows always track the 20 s plan)")  # fmt: skip
    args = ap.parse_args()
    if args.differences == "all":
        differences: tuple[str, ...] = DIFFERENCES
    elif args.differences == "none":
        differences = ()
    else:
        differences = tuple(d.strip() for d in args.differences.split(","))
        bad = [d for d in differences if d not in DIFFERENCES]
        if bad:
            ap.error(f"--differences: expected all, none or of {', '.join(DIFFERENCES)}, "
                     f"got {', '.join(bad)}")  # fmt: skip
    knows = tuple(k.strip() for k in args.estimator_knows.split(",") if k.strip())
    if any(k not in ("numbers", "lag") for k in knows):
        ap.error(f"--estimator-knows: expected numbers and/or lag, got {args.estimator_knows}")
    learns = tuple(k.strip() for k in args.estimator_learns.split(","))
    if learns == ("none",):
        learns = ()
    elif any(k not in ("numbers", "lag") for k in learns):
        ap.error("--estimator-learns: expected numbers and/or lag, or none, got "
                 f"{args.estimator_learns!r}")  # fmt: skip
    given = args.current_threshold
    if given is not None and not (math.isfinite(given) and given >= 0):
        ap.error("--current-threshold: expected a finite speed >= 0 (m/s), got "
                 f"{args.current_threshold}")  # fmt: skip
    if args.rounds < 0:
        ap.error(f"--rounds: expected a count >= 0, got {args.rounds}")
    if args.across_rounds < 0:
        ap.error(f"--across-rounds: expected a count >= 0, got {args.across_rounds}")
    if not (math.isfinite(args.attitude_scale) and args.attitude_scale > 0):
        ap.error(f"--attitude-scale: expected a finite factor > 0, got {args.attitude_scale}")
    if not (math.isfinite(args.position_scale) and args.position_scale > 0):
        ap.error(f"--position-scale: expected a finite factor > 0, got {args.position_scale}")
    if args.horizon is not None and not (math.isfinite(args.horizon) and args.horizon > 0):
        ap.error(f"--horizon: expected a finite time > 0 (s), got {args.horizon}")
    if args.intervals is not None and args.intervals < 1:
        ap.error(f"--intervals: expected a count >= 1, got {args.intervals}")
    if args.across is not None and not (math.isfinite(args.across) and args.across >= 0):
        ap.error(f"--across: expected a finite weight >= 0 (1/m^2), got {args.across}")
    if args.current_speed < 0:
        ap.error(f"--current-speed: expected a speed >= 0 (m/s), got {args.current_speed}")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()  # fmt: skip
    print(
        f"{time.strftime('%Y-%m-%d')}, commit {commit}, {platform.processor() or 'cpu'}, "
        f"casadi {getattr(ca, '__version__', '?')}"
    )
    model = build_model(terms="full")
    plan = Planner(model, intervals=100, t_final=20.0).solve(TARGET)
    if not args.skip_speed:
        try:
            load0 = " ".join(f"{v:.2f}" for v in os.getloadavg())
        except OSError:
            load0 = "?"
        print(f"load average (1, 5, 15 min) at the start: {load0}")
        steps = 20 if args.quick else 60
        periods = [float(p) for p in args.periods.split(",")]
        setup = warm_up(model, plan, periods[0])
        print(f"warm-up, the process's first closed loops (1 s simulated with each estimator, "
              f"their kernels built): {setup:.2f} s")  # fmt: skip
        rows: dict[str, dict[str, float]] = {}
        for i, period in enumerate(periods):
            tag = "" if i == 0 else f" ({period:g} s)"
            for method in ("rti", "sqp"):
                rows[method + tag] = time_package(model, plan, method, 40.0, period)
            if i == 0:  # the other estimators: 14 and 19 states (the default's 29)
                rows["rti, the plain filter"] = time_package(model, plan, "rti", 40.0, period,
                                                             learns=())  # fmt: skip
                rows["rti, the lag learnt"] = time_package(model, plan, "rti", 40.0, period,
                                                           learns=("lag",))  # fmt: skip
        rows["plain Opti + IPOPT"] = time_plain(model, plan, steps)
        base = rows["plain Opti + IPOPT"]["median"]
        print(
            "\n| controller | first step (ms) | median (ms) | p99 (ms) | plain / this "
            "(median) | closed loop vs real time |"
        )
        print("|---|---|---|---|---|---|")
        for name, r in rows.items():
            print(
                f"| {name} | {1e3 * r['first']:.1f} | {1e3 * r['median']:.2f} | "
                f"{1e3 * r['p99']:.2f} | {base / r['median']:.0f}x | {r['realtime']:.1f}x |"
            )
        print(f"\n(control period {periods[0]:g} s unless given; the plain controller "
              f"{steps} steps at 0.1 s)")  # fmt: skip
        for name, r in rows.items():
            if "feedback" in r:
                print(f"{name}: feedback phase (state in, thrust out) median "
                      f"{1e3 * r['feedback']:.3f} ms, flagged steps {r['flagged']}, closed loop "
                      f"{r['cpu_realtime']:.1f}x real time in CPU time")  # fmt: skip
        if args.rounds:
            interleaved(model, plan, periods[0], args.rounds)
        if args.across_rounds:
            across_interleaved(model, plan, periods[0], args.across_rounds)
        try:
            load = " ".join(f"{v:.2f}" for v in os.getloadavg())
        except OSError:
            load = "?"
        print(f"load average (1, 5, 15 min) at the end: {load}")
    runs = args.runs if args.runs is not None else (10 if args.quick else 100)
    if args.speed_only:
        runs = 0
    if runs:
        mc_plan = Planner(model, intervals=100, t_final=args.plan_time).solve(TARGET)
        print(f"\nMonte Carlo plan: {args.plan_time:g} s to the target, 100 intervals")
        monte_carlo(model, mc_plan, runs, args.sensors, args.oracle, args.current_speed,
                    differences, knows, learns, args.current_threshold, args.sea,
                    args.attitude_scale, args.position_scale, args.horizon,
                    args.intervals, args.across)  # fmt: skip


if __name__ == "__main__":
    main()
