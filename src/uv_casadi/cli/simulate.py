"""``uv-casadi simulate``: one run under constant thrust or a thrust file.

A run of more than :data:`STREAM_STEPS` steps is simulated in pieces of
:data:`CHUNK_STEPS` (:func:`~uv_casadi.simulation.runner.simulate_chunks`):
each piece's rows are appended to the temporary file of ``--out``'s atomic
write (the same bytes as :meth:`~uv_casadi.simulation.results.Trajectory.to_csv`
of the whole run), ``--plot`` draws a copy of at most :data:`PLOT_ROWS`
rows (every k-th, and the last), ``--animate`` shows the same copy, and the
final state comes from the last piece, so memory stays that of one piece
however long the run.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from contextlib import nullcontext
from functools import partial
from typing import IO, Any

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
from .output import check_animation, csv_stream, print_json, sidecar_record, write_with_sidecar
from .vehicle import model_flags, model_from_args

__all__ = ["CHUNK_STEPS", "COMMAND", "PLOT_ROWS", "STREAM_STEPS", "execute", "flags"]

STREAM_STEPS = 200_000
"""A run of more steps than this is simulated in pieces and streamed to ``--out``."""

CHUNK_STEPS = 100_000
"""Steps per piece of a streamed run (about 30 MB of arrays)."""

PLOT_ROWS = 20_000
"""The most rows of a streamed run that ``--plot`` draws (every k-th row, and the last)."""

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
    """Simulate, write ``--out``/``--plot``/``--animate`` with sidecars, print the end or JSON."""
    from ..simulation.runner import read_thrust_file, simulate

    x0 = state_from_degrees("--x0", args.x0) if args.x0 else None
    if args.thrust_file is not None and args.t_final is not None:
        raise UsageError.for_flag(
            "--t-final", "not allowed with --thrust-file (the run ends at its last t)"
        )
    check_animation("--animate", args.animate)
    check_outputs([("--out", args.out), ("--plot", args.plot), ("--animate", args.animate)])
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
    run_args: dict[str, Any] = {"t_final": t_final, "dt": dt, "x0": x0, "compiled": compiled}
    steps = _steps(thrust, t_final, dt)
    _check_run_size(steps, args.out)
    streamed = steps > STREAM_STEPS
    written = []
    if streamed:  # the CSV written while simulating, the figure of a decimated copy after
        with csv_stream(args.out, "--out") if args.out else nullcontext() as fh:
            last, drawn = _stream(model, thrust, steps, fh, run_args)
    else:
        last = drawn = simulate(model, thrust, **run_args)
    sim_s = time.perf_counter() - t_sim
    t_write = time.perf_counter()
    meta = last.meta["integrator"]
    integrator = {k: v for k, v in meta.items() if k != "wall_time_s"}
    record = sidecar_record(argv, model, integrator=integrator)
    if args.out:
        write = None if streamed else last.to_csv
        written.append(write_with_sidecar(args.out, write, record, flag="--out"))
    if args.plot:
        title = f"{model.name}, thrust {thrust_label(drawn.thrust[0])}"
        draw = partial(drawn.plot, title=title)
        written.append(write_with_sidecar(args.plot, draw, record, flag="--plot"))
    if args.animate:
        title = f"{model.name}, thrust {thrust_label(drawn.thrust[0])}"
        move = partial(drawn.animate, title=title)
        written.append(write_with_sidecar(args.animate, move, record, flag="--animate"))
    write_s = time.perf_counter() - t_write
    if args.json:
        print_json(
            {
                "status": "ok",
                "command": "simulate",
                "model": model.describe(),
                **last.summary(),
                "steps": meta["steps"],
                "dt": meta["dt"],
                "compiled": meta["compiled"],
                "streamed": streamed,
                "timings": {"build_s": build_s, "simulate_s": sim_s, "write_s": write_s},
                "files": written,
            }
        )
        return EXIT_OK
    s = last.summary()
    pos, att = s["position"], np.degrees(s["attitude"])
    print(
        f"t = {s['t_final']:g} s: position ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m, "
        f"roll/pitch/yaw ({att[0]:.2f}, {att[1]:.2f}, {att[2]:.2f}) deg, "
        f"speed {s['speed']:.3f} m/s"
    )
    for f in written:
        print(f"wrote {f}")
    return EXIT_OK


def _steps(thrust: Any, t_final: float | None, dt: float) -> int:
    """How many steps the run will take; 0 when the library is to refuse its numbers."""
    if t_final is None:  # a thrust file's profile, one row per step
        return int(np.shape(thrust)[0])
    if not (math.isfinite(t_final) and math.isfinite(dt) and t_final > 0 and dt > 0):
        return 0
    return round(t_final / dt)


MAX_STEPS = 10**9
"""The most steps a run may take: about an hour of the compiled loop, and with ``--out``
a CSV of some 300 GB."""

CSV_ROW_BYTES = 300
"""About what one row of the trajectory CSV takes (17 numbers of about 17 characters)."""


def _check_run_size(steps: int, out: str | None) -> None:
    """Refuse, before any work, a run too long to finish or a CSV the disk cannot hold."""
    import shutil
    from pathlib import Path

    flag = "--t-final" if steps else "--thrust-file"
    if steps > MAX_STEPS:
        raise UsageError.for_flag(
            flag,
            f"asks for {steps:.3g} steps, more than {MAX_STEPS:.0e} (hours of simulation); "
            "use a larger --dt or a shorter run",
        )
    if out:
        need = steps * CSV_ROW_BYTES
        folder = Path(out).resolve().parent
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            return
        if need > free:
            raise UsageError.for_flag(
                flag,
                f"would write about {need / 1e9:.3g} GB to --out, more than the "
                f"{free / 1e9:.3g} GB free on its disk",
            )


def _stream(
    model: Any, thrust: Any, steps: int, fh: IO[str] | None, run_args: dict[str, Any]
) -> tuple[Any, Any]:
    """Simulate in pieces of :data:`CHUNK_STEPS`, each appended to ``fh`` (when given).

    The file's bytes are those of :meth:`~uv_casadi.simulation.results.Trajectory.to_csv`
    of the whole run: the header, then every piece's rows in ``%.17g``.

    Returns
    -------
    last : Trajectory
        The last piece: its last row is the run's final state, its ``meta``
        the run's (``steps`` the run's steps).
    drawn : Trajectory
        Every k-th row of the run from t = 0, and its last: at most
        :data:`PLOT_ROWS` + 1 rows, for ``--plot``.
    """
    from ..simulation.results import Trajectory
    from ..simulation.runner import simulate_chunks

    every = max(1, math.ceil(steps / PLOT_ROWS))
    kept: list[np.ndarray] = []
    row = 0  # the run's index of the piece's first row
    last = None
    for piece in simulate_chunks(model, thrust, chunk_steps=CHUNK_STEPS, **run_args):
        data = piece.to_array()
        if fh is not None:
            if row == 0:
                fh.write(",".join(piece.names) + "\n")
            np.savetxt(fh, data, delimiter=",", fmt="%.17g")
        kept.append(data[(-row) % every :: every].copy())  # not a view: the piece goes
        row += len(piece)
        last = piece
    assert last is not None  # more than STREAM_STEPS steps: at least one piece
    if (row - 1) % every:  # the stride missed the last row
        kept.append(data[-1:])
    rows = np.concatenate(kept)
    n_thr = last.thrust.shape[1]
    extra = {name: rows[:, 13 + n_thr + j] for j, name in enumerate(last.extra)}
    drawn = Trajectory(
        t=rows[:, 0], state=rows[:, 1:13], thrust=rows[:, 13 : 13 + n_thr], extra=extra
    )
    return last, drawn


IN_RADIANS = frozenset({"x0"})
"""Typed in degrees (``--x0``'s angles and rates), passed in radians."""

COMMAND = Command(execute=execute, flags=flags, in_radians=IN_RADIANS)
