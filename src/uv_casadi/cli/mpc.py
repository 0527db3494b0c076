"""``uv-casadi mpc``: NMPC (or the LQR baseline) on a simulated vehicle unlike its model.

The controller is built from ``--model``/``--params`` and the plan's options
(``--target``, bounds, obstacles, waypoints); it first plans to the target
(the planner, ``--plan-time`` s), then tracks the plan and holds its end.
With ``--plan-file`` it tracks a plan already made (the CSV ``uv-casadi plan
--out`` writes, or any trajectory CSV with the thrust columns) instead, and
holds that plan's end.
The plant is ``--plant-model``/``--plant-params`` with the water
(``--current``, unknown to the controller), thruster gains, offsets and lag
of its own; ``--sensors`` and ``--seed`` as in the closed-loop API.
Writes the CSV of the CLI contract (the true state and the commanded thrust
first; the estimate, the actual thrusts, the held pose and per step the
solve time, iterations and flag after), its sidecar, and the figure.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np

from ..errors import InfeasibleRequestError, InputError
from .common import (
    EXIT_OK,
    Command,
    RequestNotMetError,
    UsageError,
    check_outputs,
    floats,
    state_from_degrees,
    usage_error,
)
from .output import print_json, sidecar_record, write_with_sidecar
from .vehicle import model_flags, model_from_args

__all__ = ["COMMAND", "execute", "flags"]

FLAGS = {
    "horizon": "--horizon",
    "intervals": "--intervals",
    "t_final": "--t-final",
    "period": "--period",
    "thrust_min": "--thrust-min",
    "thrust_max": "--thrust-max",
    "rate_max": "--rate-max",
    "depth_window": "--depth-window",
    "obstacles": "--obstacle",
    "waypoints": "--waypoint",
    "target": "--target",
    "method": "--method",
    "max_iterations": "--max-iterations",
    "deadline": "--deadline",
    "seed": "--seed",
    "weights": "--across-weight",
    "thrust_gain": "--thrust-gain",
    "thrust_offset": "--thrust-offset",
    "time_constant": "--thrust-lag",
    "current": "--current",
    "sensors": "--sensors",
    "t_from": "--hold-from",
    "plan": "--plan-file",
    "estimate_params": "--estimator-learns",
    "estimate_thrust_lag": "--estimator-learns",
}
"""The library's keywords -> their flags."""


def flags(args: argparse.Namespace) -> dict[str, str]:
    """:data:`FLAGS` and the model's."""
    return {**FLAGS, **model_flags(args)}


def add_flags(cmd: Any) -> None:
    """Declare the flags of ``mpc`` on a :class:`~.parser.CommandFlags`."""
    cmd.value("--target", help="target pose x,y,z,roll,pitch,yaw (m, deg); or --plan-file")
    cmd.value("--plan-file",
              help="track this plan (a CSV of uv-casadi plan --out, with f1..f4) instead of "
                   "planning to --target")  # fmt: skip
    cmd.value("--t-final", type=float, default=40.0, help="length of the run (s), default 40")
    cmd.value("--period", type=float, default=0.1, help="control period (s), default 0.1")
    cmd.value("--horizon", type=float, default=8.0, help="prediction horizon (s), default 8")
    cmd.value("--intervals", type=int, default=40, help="intervals over the horizon (default 40)")
    cmd.value("--across-weight", type=float,
              help="weight (1/m^2) of the position's error across the held heading, on top "
                   "of the position's 3000 and divided by how well the estimate knows the "
                   "position (ACROSS_SPREAD, 2 mm); default 27000 (DEFAULT_WEIGHTS), 0: "
                   "the sway weighed as the rest")  # fmt: skip
    cmd.value("--plan-time", type=float, default=20.0,
              help="duration of the plan to the target that the controller tracks (s), "
                   "default 20")  # fmt: skip
    cmd.value("--hold-from", type=float,
              help="the hold errors reported are the largest from this time (s); default "
                   "the last 10 s of the run")  # fmt: skip
    cmd.value("--method", default="rti",
              help="rti (one SQP iteration per step, default), sqp (iterate to convergence) "
                   "or lqr (time-varying LQR along the plan: the baseline)")  # fmt: skip
    cmd.value("--max-iterations", type=int, default=10, help="SQP iterations per step (sqp)")
    cmd.value("--deadline", type=float, help="wall-clock budget per step (s)")
    cmd.value("--thrust-min", type=float, default=-40.0, help="N (default -40)")
    cmd.value("--thrust-max", type=float, default=40.0, help="N (default 40)")
    cmd.value("--rate-max", type=float, help="bound on |df/dt| (N/s)")
    cmd.value("--depth-window", help="zmin,zmax (m, down positive)")
    cmd.value("--obstacle", action="append", default=[], help="sphere x,y,z,r (m); repeatable")
    cmd.value("--waypoint", action="append", default=[],
              help="x,y,z (m) the plan passes on the way (repeatable)")  # fmt: skip
    cmd.value("--model", default="full", help="the controller's model preset (default: full)")
    cmd.value("--terms", help="comma-separated model terms instead of a preset")
    cmd.value("--kinematics", default="quaternion", help=argparse.SUPPRESS)
    cmd.value("--params", help="the controller's parameter file (or a shipped name)")
    cmd.value("--plant-model", help="the plant's model preset (default: the controller's)")
    cmd.value("--plant-params", help="the plant's parameter file (default: the controller's)")
    cmd.value("--current", help="the plant's water N,E,D (m/s), unknown to the controller")
    cmd.value("--thrust-gain", help="the plant's thruster gains g1,g2,g3,g4 (-)")
    cmd.value("--thrust-offset", help="the plant's thruster offsets o1,o2,o3,o4 (N)")
    cmd.value("--thrust-lag", type=float, help="the plant's thrust time constant (s)")
    cmd.value("--sensors", default="default", help="default, perfect or a sensors TOML file")
    cmd.value("--estimator-learns",
              help="what the estimator learns of the plant as it goes: numbers (its drag, "
                   "added mass, lift, CB height and thruster gains, as factors on the "
                   "controller's, mismatch_params(); the NMPC takes them too, not --method "
                   "lqr) and/or lag (the thrusters' time constant, from a prior of 0.05 s), "
                   "comma-separated, or none (the plain filter: the controller's numbers, the "
                   "thrust at once); default numbers,lag, tuned as a filter that learns the "
                   "vehicle (LEARNT_MODEL_ERROR, LEARNT_CURRENT_NOISE), none with --method "
                   "lqr (which takes neither numbers nor a current)")  # fmt: skip
    cmd.value("--current-threshold", type=float,
              help="current speed (m/s) from which the held heading faces into the estimated "
                   "current (once it is also three standard deviations from still water; not "
                   "--method lqr); default the estimator's: 0.01 (LEARNT_CURRENT_THRESHOLD) "
                   "for one that learns numbers and lag, else 0.04 "
                   "(DEFAULT_CURRENT_THRESHOLD)")  # fmt: skip
    cmd.value("--seed", type=int, default=0, help="seeds the plant and the sensors (default 0)")
    cmd.value("--out", help="write the run's CSV (and a .json sidecar)")
    cmd.value("--plot", help="write the figure: .png, .pdf or .svg (and a .json sidecar)")
    cmd.switch("--quiet", help="no progress on stderr")
    cmd.switch("--json", help="print the result as one JSON object")


def _progress(quiet: bool) -> Any:
    if quiet or not sys.stderr.isatty():
        return None
    width = 30

    def show(k: int, n: int) -> None:
        if n <= 0 or (k % max(n // 100, 1) and k != n):
            return
        done = int(width * k / n)
        sys.stderr.write(f"\rmpc [{'#' * done}{'.' * (width - done)}] {k}/{n} steps")
        if k == n:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _learns(given: str) -> frozenset[str]:
    """``--estimator-learns``: ``numbers`` and/or ``lag``, or ``none`` (exit 2 otherwise)."""
    parts = [w.strip() for w in str(given).split(",")]
    if parts == ["none"]:
        return frozenset()
    if any(w not in ("numbers", "lag") for w in parts):
        raise UsageError.for_flag(
            "--estimator-learns",
            f"expected numbers and/or lag (comma-separated) or none, got {given!r}",
        )
    return frozenset(parts)


def _read_plan(path: str, n_thrusters: int) -> Any:
    """The plan of ``--plan-file``: a trajectory with its thrusts (exit 2 naming the flag)."""
    from ..simulation import Trajectory

    try:
        plan = Trajectory.from_csv(path)
    except InputError as exc:
        raise usage_error(exc, {"path": "--plan-file"}, fallback="--plan-file") from None
    thrust = None if plan.thrust is None else np.asarray(plan.thrust, dtype=float)
    if thrust is None or thrust.ndim != 2 or thrust.shape[1] != n_thrusters:
        got = "none" if thrust is None else f"{thrust.shape[-1]} columns"
        raise UsageError.for_flag(
            "--plan-file",
            f"{path}: must hold the thrusts f1..f{n_thrusters} of the plan, got {got}",
        )
    if len(plan.t) < 2 or not np.all(np.isfinite(thrust[: len(plan.t) - 1])):
        raise UsageError.for_flag(
            "--plan-file", f"{path}: must hold at least two rows with finite thrusts"
        )
    return plan


def execute(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Plan, run the closed loop, write ``--out``/``--plot``, print the summary or JSON.

    Raises
    ------
    RequestNotMetError
        When no plan to the target is found (exit 3, nothing written).
    """
    from ..closedloop import Plant
    from ..control import (
        MpcOptions,
        NonlinearMPC,
        Reference,
        TrackingLQR,
        closed_loop,
        default_estimator,
        mismatch_params,
    )
    from ..model.paramfile import load_params
    from ..ocp import Planner

    if (args.target is None) == (args.plan_file is None):
        raise UsageError.for_flag(
            "--target", "give the target pose, or a plan to track with --plan-file (one of them)"
        )
    obstacles = [floats("--obstacle", o, 4, " (m)") for o in args.obstacle]
    waypoints = [floats("--waypoint", w, 3, " (m)") for w in args.waypoint]
    window: tuple[float, float] | None = None
    if args.depth_window:
        z_min, z_max = floats("--depth-window", args.depth_window, 2, " (m)")
        window = (z_min, z_max)
    method = args.method
    if method not in ("rti", "sqp", "lqr"):
        raise UsageError.for_flag("--method", f"must be rti, sqp or lqr, got {method!r}")
    check_outputs([("--out", args.out), ("--plot", args.plot)])
    given_learns = args.estimator_learns
    if given_learns is None:  # closed_loop's default: learning buys the LQR nothing
        given_learns = "none" if method == "lqr" else "numbers,lag"
    learns = _learns(given_learns)
    given = args.current_threshold
    if given is not None and not (math.isfinite(given) and given >= 0):
        raise UsageError.for_flag(
            "--current-threshold", f"expected a finite current speed >= 0 (m/s), got {given:g}"
        )
    across = args.across_weight
    if across is not None and not (math.isfinite(across) and across >= 0):
        raise UsageError.for_flag(
            "--across-weight", f"expected a finite weight >= 0 (1/m^2), got {across:g}"
        )
    if across is not None and method == "lqr":
        raise UsageError.for_flag(
            "--across-weight", "is the NMPC's (--method rti or sqp); the LQR baseline has none"
        )
    current = floats("--current", args.current, 3, " (m/s)") if args.current else None
    n_thr = 4
    gain = floats("--thrust-gain", args.thrust_gain, n_thr) if args.thrust_gain else None
    offset = floats("--thrust-offset", args.thrust_offset, n_thr) if args.thrust_offset else None
    # --current is the plant's water: the controller's model keeps its own numbers
    model = model_from_args(argparse.Namespace(**{**vars(args), "current": None}))
    plant_params: Any = model.params
    if args.plant_params:
        try:
            plant_params = load_params(args.plant_params)
        except InputError as exc:
            raise usage_error(exc, {}, fallback="--plant-params") from None
    plant_terms = args.plant_model if args.plant_model else (args.terms or args.model)
    plant = Plant(
        plant_params, terms=plant_terms, current=current, thrust_gain=gain,
        thrust_offset=offset, time_constant=args.thrust_lag, disturbance=(0.0,) * 6,
    )  # fmt: skip
    try:
        plant.reset(None, 0)
    except InputError as exc:
        raise usage_error(exc, {"terms": "--plant-model", "current": "--current",
                                "thrust_gain": "--thrust-gain",
                                "thrust_offset": "--thrust-offset",
                                "time_constant": "--thrust-lag"},
                          fallback="--plant-params") from None  # fmt: skip
    plan: Any
    if args.plan_file is not None:
        plan = _read_plan(args.plan_file, model.n_thrusters)
        target = plan.state[-1, :6].copy()
        plan_cost = None
    else:
        target = state_from_degrees("--target", args.target, (6,))
        fractions = [(i + 1) / (len(waypoints) + 1) for i in range(len(waypoints))]
        planner = Planner(
            model, intervals=100, t_final=args.plan_time, thrust_min=args.thrust_min,
            thrust_max=args.thrust_max, rate_max=args.rate_max, depth_window=window,
            obstacles=len(obstacles), waypoints=fractions,
        )  # fmt: skip
        try:
            plan = planner.solve(target, obstacles=obstacles, waypoints=waypoints)
        except InfeasibleRequestError as exc:
            raise RequestNotMetError(
                exc.reason, heading="cannot plan this", status="refused"
            ) from None
        if not plan.success:
            raise RequestNotMetError(plan.message, heading="no plan to track", status="failed")
        plan_cost = plan.cost
    estimator = default_estimator(
        model, learn=False, estimate_thrust_lag="lag" in learns,
        estimate_params=mismatch_params(model) if "numbers" in learns else None,
    )  # fmt: skip
    try:  # no --current-threshold: None, closed_loop's (the estimator's) for the run
        reference = Reference.track(plan, current_threshold=args.current_threshold)
    except InputError as exc:
        raise usage_error(exc, {"plan": "--plan-file"}, fallback="--plan-file") from None
    options = MpcOptions(
        horizon=args.horizon, intervals=args.intervals,
        method="rti" if method == "lqr" else method, max_iterations=args.max_iterations,
        deadline=args.deadline, thrust_min=args.thrust_min, thrust_max=args.thrust_max,
        rate_max=args.rate_max, depth_window=window, obstacles=obstacles,
        weights={} if across is None else {"across": across},
    )  # fmt: skip
    controller: Any
    if method == "lqr":
        controller = TrackingLQR(model, reference, period=args.period, options=options)
    else:
        controller = NonlinearMPC(model, reference, options)
    result = closed_loop(
        controller, plant, sensors=args.sensors, estimator=estimator, t_final=args.t_final,
        period=args.period, seed=args.seed, progress=_progress(args.quiet),
    )  # fmt: skip
    hold_from = max(args.t_final - 10.0, 0.0) if args.hold_from is None else args.hold_from
    pos, att = result.hold_error(hold_from)
    parts = result.hold_error_parts(hold_from)  # the same window and pose, axis by axis
    by_axis = {f"{k}_m": parts[k] for k in ("along", "across", "depth")}
    by_axis.update({f"{k}_deg": math.degrees(parts[k]) for k in ("roll", "pitch", "yaw")})
    by_axis["speed_m_s"] = parts["speed"]
    stats = result.solve_time_stats()
    summary = {
        "status": "ok", "command": "mpc", "method": method,
        "hold_from_s": hold_from, "hold_position_error_m": pos,
        "hold_attitude_error_deg": math.degrees(att), "hold_error_by_axis": by_axis,
        "solve_time_median_s": stats["median"], "solve_time_p99_s": stats["p99"],
        "solve_time_max_s": stats["max"], "feedback_time_median_s": stats["feedback_median"],
        "flagged_steps": result.n_flagged, "steps": len(result.status),
        "estimated_thrust_time_constant_s": result.meta["estimator"].get(
            "thrust_time_constant_estimate") if "lag" in learns else None,
        "estimated_param_factors": result.meta["estimator"].get("param_factors_estimate"),
        "max_abs_thrust_n": float(np.abs(result.thrust).max()),
        "plan_cost": plan_cost, "plan_file": args.plan_file,
    }  # fmt: skip
    record = sidecar_record(
        argv, model, controller=result.controller, plant=result.meta.get("plant"),
        estimator=result.meta.get("estimator"), target=target.tolist(), result=summary,
    )  # fmt: skip
    written = []
    if args.out:
        names, rows = result.columns()

        def write_csv(path: Any) -> None:
            from ..files import atomic_path

            with atomic_path(path) as tmp:
                np.savetxt(tmp, rows, delimiter=",", header=",".join(names), comments="",
                           fmt="%.10g")  # fmt: skip

        written.append(write_with_sidecar(args.out, write_csv, record, flag="--out"))
    if args.plot:
        draw = partial(result.plot_control, plan=plan, period=args.period)
        written.append(write_with_sidecar(args.plot, draw, record, flag="--plot"))
    summary["files"] = written
    if args.json:
        print_json(summary)
        return EXIT_OK
    print(
        f"mpc ({method}): held within {pos:.3f} m and {math.degrees(att):.2f} deg over "
        f"{hold_from:g}-{args.t_final:g} s; solve median {stats['median'] * 1e3:.2f} ms, "
        f"p99 {stats['p99'] * 1e3:.2f} ms; {result.n_flagged} flagged step(s) of "
        f"{len(result.status)}"
    )
    for f in written:
        print(f"wrote {f}")
    return EXIT_OK


IN_RADIANS = frozenset({"target"})
"""Typed in degrees (``--target``), passed in radians."""

COMMAND = Command(execute=execute, flags=flags, in_radians=IN_RADIANS)
