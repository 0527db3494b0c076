"""``uv-casadi plan``: the optimal thrust profile to a target pose.

:class:`~uv_casadi.ocp.planner.Planner` checks its options and the request
(intervals, substeps, objective, solver, bounds, tolerances, obstacles,
waypoints...) and names its keyword in the error; :data:`FLAGS` names the
flag.  Here remain the command line's own checks: numbers typed as text, how
many there are, degrees, output paths.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from functools import partial

from ..errors import InfeasibleRequestError
from .common import (
    EXIT_OK,
    Command,
    RequestNotMetError,
    UsageError,
    check_outputs,
    floats,
    state_from_degrees,
)
from .output import check_animation, print_json, sidecar_record, write_with_sidecar
from .vehicle import model_flags, model_from_args

__all__ = ["COMMAND", "execute", "flags"]

FLAGS = {
    "intervals": "--intervals",
    "t_final": "--t-final",
    "free_time": "--free-time",
    "objective": "--objective",
    "time_weight": "--time-weight",
    "substeps": "--substeps",
    "thrust_min": "--thrust-min",
    "thrust_max": "--thrust-max",
    "rate_max": "--rate-max",
    "depth_window": "--depth-window",
    "obstacles": "--obstacle",
    "waypoints": "--waypoint",
    "target_tolerance": "--target-tol",
    "end_speed_tolerance": "--end-speed-tol",
    "solver": "--solver",
    "compiled": "--compiled",
    "target": "--target",
    "x0": "--start",
    "model": "--params",  # a model the planner cannot take: a thruster lag, from the file
}
"""The keywords of :class:`~uv_casadi.ocp.planner.Planner` and of its
:meth:`~uv_casadi.ocp.planner.Planner.solve` -> their flags."""


def flags(args: argparse.Namespace) -> dict[str, str]:
    """:data:`FLAGS` and the model's."""
    return {**FLAGS, **model_flags(args)}


def execute(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Plan, write ``--out``/``--plot`` with sidecars, print the summary or JSON.

    Raises
    ------
    RequestNotMetError
        When the planner refuses the request, or finds no plan (exit 3,
        nothing written).
    """
    from ..ocp import Planner

    target = state_from_degrees("--target", args.target, (6,))
    start = state_from_degrees("--start", args.start, (6, 12)) if args.start else None
    obstacles = [floats("--obstacle", o, 4, " (m)") for o in args.obstacle]
    waypoints, fractions = [], []
    for i, text in enumerate(args.waypoint):
        values = floats("--waypoint", text, (3, 4))
        waypoints.append(values[:3])
        fractions.append(values[3] if len(values) == 4 else (i + 1) / (len(args.waypoint) + 1))
    window = None
    if args.depth_window:
        z_min, z_max = floats("--depth-window", args.depth_window, 2, " (m)")
        window = (z_min, z_max)
    tolerance = (0.0, 0.0)
    if args.target_tol:
        position_tol, attitude_tol = floats("--target-tol", args.target_tol, 2)
        tolerance = (position_tol, math.radians(attitude_tol))
    energy_in_free_time = args.objective == "energy" and args.free_time
    if args.time_weight is not None and (not args.free_time or args.objective == "time"):
        needs = "needs --free-time" if not args.free_time else "is not for --objective time"
        raise UsageError.for_flag(
            "--time-weight",
            f"weighs the duration in the energy objective with --free-time; it {needs}",
        )
    time_weight = 1.0 if args.time_weight is None else args.time_weight
    check_animation("--animate", args.animate)
    check_outputs([("--out", args.out), ("--plot", args.plot), ("--animate", args.animate)])
    model = model_from_args(args)
    t_build = time.perf_counter()
    planner = Planner(
        model,
        intervals=args.intervals,
        t_final=20.0 if args.t_final is None else args.t_final,
        free_time=args.free_time,
        objective=args.objective,
        time_weight=time_weight if energy_in_free_time else 0.0,
        substeps=args.substeps,
        thrust_min=args.thrust_min,
        thrust_max=args.thrust_max,
        rate_max=args.rate_max,
        depth_window=window,
        obstacles=len(obstacles),
        waypoints=fractions,
        target_tolerance=tolerance,
        end_speed_tolerance=args.end_speed_tol,
        solver=args.solver,
        compiled=args.compiled,
    )
    build_s = time.perf_counter() - t_build
    # the NLP, its derivatives and solver (with --compiled: C generated, compiled or found
    # in the cache, and loaded), timed on their own rather than hidden in the first solve
    t_nlp = time.perf_counter()
    planner.build()
    nlp_s = time.perf_counter() - t_nlp
    timings = {"build_s": build_s, "nlp_s": nlp_s}
    if args.compiled:
        timings["compile_s"] = nlp_s
    try:
        result = planner.solve(target, x0=start, obstacles=obstacles, waypoints=waypoints)
    except InfeasibleRequestError as exc:
        raise RequestNotMetError(exc.reason, heading="cannot plan this", status="refused") from None
    summary = result.summary()
    summary["solver_status"] = summary.pop("status")
    if not result.success:
        raise RequestNotMetError(
            result.message,
            heading="no plan",
            status="failed",
            details={**summary, "command": "plan"},
        )
    traj = result.trajectory
    record = sidecar_record(
        argv,
        model,
        planner=planner.describe(),
        solver=result.summary(),
        target=target.tolist(),
        obstacles=obstacles,
        waypoints=waypoints,
    )
    written = []
    if args.out:
        written.append(write_with_sidecar(args.out, traj.to_csv, record, flag="--out"))
    if args.plot:
        from ..plotting import plot_plan

        title = f"plan to {args.target} ({model.name}), J = {result.cost:.4g}"
        bounds = (args.thrust_min, args.thrust_max)
        draw = partial(
            plot_plan, traj, obstacles=obstacles, target=target, thrust_bounds=bounds, title=title
        )
        written.append(write_with_sidecar(args.plot, draw, record, flag="--plot"))
    if args.animate:
        move = partial(traj.animate, title=f"plan to {args.target} ({model.name})",
                       obstacles=obstacles, target=target)  # fmt: skip
        written.append(write_with_sidecar(args.animate, move, record, flag="--animate"))
    if args.json:
        print_json({**summary, "status": "ok", "command": "plan",
                    **{k: v for k, v in traj.summary().items() if k != "t_final"},
                    "timings": {**timings, "solve_s": result.solve_time},
                    "files": written})  # fmt: skip
        return EXIT_OK
    print(
        f"plan: {result.message}; cost {result.cost:.6g}, T = {result.t_final:.4g} s, "
        f"solve {result.solve_time * 1e3:.0f} ms (build {build_s * 1e3:.0f} ms, "
        f"{'NLP compiled' if args.compiled else 'NLP'} {nlp_s * 1e3:.0f} ms)"
    )
    for f in written:
        print(f"wrote {f}")
    return EXIT_OK


IN_RADIANS = frozenset({"target", "x0", "target_tolerance"})
"""Typed in degrees (``--target``, ``--start``, ``--target-tol``'s attitude), passed in radians."""

COMMAND = Command(execute=execute, flags=flags, in_radians=IN_RADIANS)
