"""``uv-casadi simulate``: one run under constant thrust or a thrust file."""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np

from .common import (
    EXIT_OK,
    Command,
    UsageError,
    check_outputs,
    floats,
    state_from_degrees,
    thrust_label,
)
from .output import print_json, sidecar_record, write_with_sidecar
from .vehicle import model_flags, model_from_args

__all__ = ["COMMAND", "execute", "flags"]

FLAGS = {
    "dt": "--dt",
    "t_final": "--t-final",
    "x0": "--x0",
    "thrust": "--thrust",
    "path": "--thrust-file",
    "compiled": "--no-compile",
}
"""The arguments of :func:`~uv_casadi.simulation.runner.simulate` and
:func:`~uv_casadi.simulation.runner.read_thrust_file` -> their flags."""


def flags(args: argparse.Namespace) -> dict[str, str]:
    """:data:`FLAGS` and the model's; the thrust is ``--thrust-file``'s when it comes from one."""
    table = {**FLAGS, **model_flags(args)}
    if args.thrust_file is not None:
        table["thrust"] = "--thrust-file"
    return table


def execute(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Simulate, write ``--out``/``--plot`` with sidecars, print the end state or JSON."""
    from ..simulation.runner import read_thrust_file, simulate

    x0 = state_from_degrees("--x0", args.x0) if args.x0 else None
    if args.thrust_file is not None and args.t_final is not None:
        raise UsageError.for_flag(
            "--t-final", "not allowed with --thrust-file (the run ends at its last t)"
        )
    check_outputs([("--out", args.out), ("--plot", args.plot)])
    t_build = time.perf_counter()
    model = model_from_args(args)
    thrust: Any
    if args.thrust is not None:
        thrust = np.array(floats("--thrust", args.thrust, unit=" (N)"))
        dt = 0.01 if args.dt is None else args.dt
        t_final = 20.0 if args.t_final is None else args.t_final
    else:
        thrust, dt, file_x0 = read_thrust_file(
            args.thrust_file, args.dt, n_thrusters=model.n_thrusters
        )
        x0 = file_x0 if x0 is None else x0
        t_final = None
    build_s = time.perf_counter() - t_build
    t_sim = time.perf_counter()
    compiled = False if args.no_compile else None
    traj = simulate(model, thrust, t_final=t_final, dt=dt, x0=x0, compiled=compiled)
    sim_s = time.perf_counter() - t_sim
    t_write = time.perf_counter()
    integrator = {k: v for k, v in traj.meta["integrator"].items() if k != "wall_time_s"}
    record = sidecar_record(argv, model, integrator=integrator)
    title = f"{model.name}, thrust {thrust_label(traj.thrust[0])}"
    written = []
    if args.out:
        written.append(write_with_sidecar(args.out, traj.to_csv, record, flag="--out"))
    if args.plot:
        draw = partial(traj.plot, title=title)
        written.append(write_with_sidecar(args.plot, draw, record, flag="--plot"))
    write_s = time.perf_counter() - t_write
    if args.json:
        print_json(
            {
                "status": "ok",
                "command": "simulate",
                "model": model.describe(),
                **traj.summary(),
                "steps": len(traj) - 1,
                "dt": traj.meta["integrator"]["dt"],
                "compiled": traj.meta["integrator"]["compiled"],
                "timings": {"build_s": build_s, "simulate_s": sim_s, "write_s": write_s},
                "files": written,
            }
        )
        return EXIT_OK
    s = traj.summary()
    pos, att = s["position"], np.degrees(s["attitude"])
    print(
        f"t = {s['t_final']:g} s: position ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m, "
        f"roll/pitch/yaw ({att[0]:.2f}, {att[1]:.2f}, {att[2]:.2f}) deg, "
        f"speed {s['speed']:.3f} m/s"
    )
    for f in written:
        print(f"wrote {f}")
    return EXIT_OK


IN_RADIANS = frozenset({"x0"})
"""Typed in degrees (``--x0``'s angles and rates), passed in radians."""

COMMAND = Command(execute=execute, flags=flags, in_radians=IN_RADIANS)
