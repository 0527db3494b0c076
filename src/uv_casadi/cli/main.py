"""The ``uv-casadi`` command line.

Angles on the command line are degrees (rates deg/s); files and the Python
API are SI and radians.  Exit codes: 0 success; 2 bad input (one line on
stderr naming the argument); 1 numerical failure (non-finite state, Euler
singularity: the message says when); 3 a request that cannot be met.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..errors import InputError, SimulationError
from ..files import write_sidecar

__all__ = ["main", "run"]

PROG = "uv-casadi"
DEFAULT_MODEL = "restoring"
CASE_MODELS = ("ideal", "restoring", "full")
EXIT_OK, EXIT_NUMERICAL, EXIT_INPUT, EXIT_CANNOT = 0, 1, 2, 3

X0_HELP = (
    "initial state x,y,z,roll,pitch,yaw,u,v,w,p,q,r "
    "(m, deg, m/s, deg/s; default: at rest at the origin)"
)


class CliInputError(Exception):
    """A bad command line; printed as one line, exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise CliInputError(message)


def _floats(arg: str, text: str, count: int | tuple[int, ...], unit: str = "") -> list[float]:
    counts = (count,) if isinstance(count, int) else count
    parts = [p.strip() for p in text.split(",")]
    want = " or ".join(str(c) for c in counts)
    if len(parts) not in counts:
        raise CliInputError(
            f"argument {arg}: expected {want} comma-separated numbers{unit}, got {len(parts)}"
        )
    values = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise CliInputError(f"argument {arg}: {p!r} is not a number") from None
        if not math.isfinite(v):
            raise CliInputError(f"argument {arg}: values must be finite, got {p!r}")
        values.append(v)
    return values


def _positive(arg: str, value: float | None) -> None:
    if value is not None and (not math.isfinite(value) or value <= 0):
        raise CliInputError(f"argument {arg}: must be a positive number of seconds, got {value:g}")


def _x0_from_cli(values: list[float]) -> np.ndarray:
    x0 = np.array(values, dtype=float)
    x0[3:6] = np.radians(x0[3:6])
    x0[9:12] = np.radians(x0[9:12])
    return x0


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    opts: set[str] = set()
    for action in parser._actions:
        if action.nargs != 0 and action.option_strings:
            opts.update(action.option_strings)
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                opts |= _value_options(sub)
    return opts


def _join_values(argv: list[str], options: set[str]) -> list[str]:
    """``--target -5,0,0`` -> ``--target=-5,0,0`` so values may start with a minus."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in options and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            nxt = argv[i + 1]
            if nxt[1:2].isdigit() or nxt[1:2] == "." or nxt.lower() in ("-inf", "-nan"):
                out.append(f"{tok}={nxt}")
                i += 2
                continue
        out.append(tok)
        i += 1
    return out


def _add_model_options(p: argparse.ArgumentParser, *, default: str = DEFAULT_MODEL) -> None:
    from ..model.vehicle import PRESETS, TERMS

    p.add_argument(
        "--model",
        default=default,
        help=f"model preset: {', '.join(PRESETS)} (default: {default})",
    )
    p.add_argument(
        "--terms",
        help=f"comma-separated model terms instead of a preset (known: {', '.join(TERMS)})",
    )
    p.add_argument(
        "--kinematics",
        default="quaternion",
        help="attitude kinematics: quaternion (default, no singularity) or euler (the paper's)",
    )
    _add_params_options(p)
    p.add_argument(
        "--no-compile",
        action="store_true",
        help="use the interpreted CasADi integrator instead of compiled C",
    )


def _add_params_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", help="vehicle parameter file (TOML, as 'uv-casadi params' prints)")
    p.add_argument(
        "--current",
        help="constant ocean current N,E,D (m/s); needs the current term (--model full)",
    )


def _build_parser() -> _Parser:
    parser = _Parser(
        prog=PROG,
        description=(
            "Simulate the four-thruster rudderless underwater drone (ENSEM Casablanca). "
            "Angles on the command line are degrees; files are SI units and radians."
        ),
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    sim_text = (
        "Simulate the vehicle under constant thrust or a thrust file (RK4). "
        "Angles are degrees on the command line, radians in the CSV."
    )
    sim = sub.add_parser("simulate", help="simulate one thrust case", description=sim_text)
    src = sim.add_mutually_exclusive_group(required=True)
    src.add_argument("--thrust", help="constant thrust F1,F2,F3,F4 (N)")
    src.add_argument(
        "--thrust-file",
        help="CSV with columns t,f1..f4 (e.g. a plan's output); each row held until the next t",
    )
    sim.add_argument("--t-final", type=float, help="duration (s); default 20, or the file's last t")
    sim.add_argument("--dt", type=float, help="RK4 step (s); default 0.01, or the file's step")
    _add_model_options(sim)
    sim.add_argument("--x0", help=X0_HELP)
    sim.add_argument("--out", help="write the trajectory CSV here (and a .json sidecar)")
    sim.add_argument("--plot", help="write a PNG figure here (and a .json sidecar)")
    sim.add_argument("--json", action="store_true", help="print one JSON object on stdout")

    cases_text = (
        "Simulate the thrust cases [14,14,22,22], [14,21,33,22], [20,20,10,10] N of the paper's "
        "section 6.2 in the ideal, restoring and full models, write a CSV and a figure per case "
        "and model and a figure comparing the models per case, and print a table."
    )
    cases = sub.add_parser(
        "cases", help="the paper's three thrust cases (section 6.2)", description=cases_text
    )
    cases.add_argument(
        "--out-dir", default="uv-casadi-cases", help="output folder (default: uv-casadi-cases)"
    )
    cases.add_argument(
        "--model",
        action="append",
        help=f"a preset to run (repeatable; default: {', '.join(CASE_MODELS)})",
    )
    cases.add_argument("--kinematics", default="quaternion", help="quaternion (default) or euler")
    cases.add_argument("--t-final", type=float, default=20.0, help="duration (s), default 20")
    cases.add_argument("--dt", type=float, default=0.01, help="RK4 step (s), default 0.01")
    cases.add_argument("--no-plot", action="store_true", help="write the CSVs only")
    _add_params_options(cases)
    cases.add_argument("--no-compile", action="store_true", help="interpreted integrator")
    cases.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    lin = sub.add_parser(
        "linearize",
        help="exact linear model at rest or in trimmed cruise, and its analysis",
        description="Linearise the model exactly (CasADi Jacobians) at rest, or at steady "
        "straight cruise at --speed U (trimmed thrusts), and report eigenvalues, the roll and "
        "pitch modes, controllability and observability.",
    )
    lin.add_argument("--model", default="full", help="model preset (default: full)")
    lin.add_argument("--terms", help="comma-separated model terms instead of a preset")
    lin.add_argument("--kinematics", default="quaternion", help=argparse.SUPPRESS)
    lin.add_argument("--speed", type=float, default=0.0, help="cruise speed U (m/s), default 0")
    lin.add_argument(
        "--sensors",
        default="z,phi,theta,psi,u,v,w,p,q,r",
        help="measured states for the observability test (default: depth, attitude, "
        "body velocities and rates)",
    )
    _add_params_options(lin)
    lin.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pl = sub.add_parser(
        "plan",
        help="optimal thrust profile to a target pose (IPOPT or FATROP)",
        description="Find the thrust profile that takes the vehicle from --start to --target "
        "(multiple shooting over RK4, IPOPT or FATROP). Angles in degrees. Exit 3 when the "
        "request is refused, infeasible or not converged (nothing is written then).",
    )
    pl.add_argument("--target", required=True, help="target pose x,y,z,roll,pitch,yaw (m, deg)")
    pl.add_argument(
        "--start",
        help="start: a pose at rest x,y,z,roll,pitch,yaw or a full state of 12 values "
        "(m, deg, m/s, deg/s); default at rest at the origin",
    )
    timing = pl.add_mutually_exclusive_group()
    timing.add_argument("--t-final", type=float, help="duration (s), default 20")
    timing.add_argument("--free-time", action="store_true", help="optimise the duration too")
    pl.add_argument("--objective", default="energy", help="energy (default) or time")
    pl.add_argument(
        "--time-weight", type=float, default=1.0,
        help="weight (N^2) of the duration in the energy objective with --free-time (default 1)",
    )  # fmt: skip
    pl.add_argument("--intervals", type=int, default=100, help="shooting intervals (default 100)")
    pl.add_argument("--substeps", type=int, default=4, help="RK4 steps per interval (default 4)")
    pl.add_argument("--thrust-min", type=float, default=-40.0, help="N (default -40)")
    pl.add_argument("--thrust-max", type=float, default=40.0, help="N (default 40)")
    pl.add_argument("--rate-max", type=float, help="bound on |df/dt| (N/s)")
    pl.add_argument("--depth-window", help="zmin,zmax (m, down positive) kept on the grid")
    pl.add_argument(
        "--obstacle", action="append", default=[], help="sphere x,y,z,r (m); repeatable"
    )
    pl.add_argument(
        "--waypoint", action="append", default=[],
        help="x,y,z (m) passed on the way, at evenly spaced times unless x,y,z,fraction "
        "(repeatable)",
    )  # fmt: skip
    pl.add_argument("--end-speed-tol", type=float, default=0.0, help="end at rest within (m/s)")
    pl.add_argument(
        "--solver", default="ipopt",
        help="ipopt (default, every option) or fatrop (stage-wise Riccati; fixed time, no "
        "--rate-max)",
    )  # fmt: skip
    pl.add_argument(
        "--compiled", action="store_true",
        help="compile the NLP to C once (about 10 s of gcc) and cache it on disk",
    )  # fmt: skip
    pl.add_argument(
        "--target-tol", help="position (m) and attitude (deg) tolerance at the target: P,A"
    )
    pl.add_argument(
        "--model", default=DEFAULT_MODEL, help=f"model preset (default: {DEFAULT_MODEL})"
    )
    pl.add_argument("--terms", help="comma-separated model terms instead of a preset")
    pl.add_argument("--kinematics", default="quaternion", help=argparse.SUPPRESS)
    _add_params_options(pl)
    pl.add_argument("--out", help="write the plan's trajectory CSV (and a .json sidecar)")
    pl.add_argument("--plot", help="write the plan's figure (PNG, and a .json sidecar)")
    pl.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    par = sub.add_parser(
        "params",
        help="print the default vehicle's full parameter file (TOML)",
        description="Print the complete TOML parameter file of the default vehicle (or of "
        "--params FILE, resolved), every coefficient with its unit.",
    )
    par.add_argument("--params", help="a parameter file to read, check and print in full")
    return parser


def _cmd_linearize(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from ..analysis.linearisation import (
        controllability,
        linearize,
        modes,
        observability,
        oscillation,
    )
    from ..analysis.trim import trim_cruise

    if not math.isfinite(args.speed) or args.speed < 0:
        raise CliInputError(
            f"argument --speed: must be a non-negative number (m/s), got {args.speed:g}"
        )
    model = _model_from_args(args)
    sensors = [s.strip() for s in args.sensors.split(",") if s.strip()]
    trim = trim_cruise(model, args.speed)
    if not trim.success:
        print(f"{PROG}: cannot cruise at {args.speed:g} m/s: {trim.message}", file=sys.stderr)
        return EXIT_CANNOT
    sys_ = linearize(model, trim.state, trim.thrust)
    try:
        obs = observability(sys_, sensors)
    except InputError as exc:
        raise CliInputError(f"argument --sensors: {exc}") from None
    ctrb = controllability(sys_)
    found = modes(sys_)
    osc: dict[str, dict[str, float] | None] = {}
    for motion in ("roll", "pitch"):
        try:
            wn, zeta = oscillation(sys_, motion)
            osc[motion] = {"natural_frequency": wn, "damping_ratio": zeta}
        except InputError:
            osc[motion] = None
    if args.json:
        out = {
            "status": "ok",
            "command": "linearize",
            "model": model.describe(),
            "speed": args.speed,
            "trim": {"pitch": trim.pitch, "thrust": trim.thrust.tolist()},
            "states": [str(s) for s in sys_.state_labels],
            "inputs": [str(s) for s in sys_.input_labels],
            "A": np.asarray(sys_.A).tolist(),
            "B": np.asarray(sys_.B).tolist(),
            "eigenvalues": [[m.eigenvalue.real, m.eigenvalue.imag] for m in found],
            "modes": [
                {"eigenvalue": [m.eigenvalue.real, m.eigenvalue.imag], "motions": list(m.motions)}
                for m in found
            ],
            "oscillations": osc,
            "controllable_rank": ctrb.rank,
            "uncontrollable_states": list(ctrb.missing_states),
            "uncontrollable_modes": list(ctrb.missing_motions),
            "sensors": sensors,
            "observable_rank": obs.rank,
            "unobservable_states": list(obs.missing_states),
        }
        print(json.dumps(out))
        return EXIT_OK
    where = "rest" if args.speed == 0 else f"cruise U = {args.speed:g} m/s"
    print(
        f"{model.name} model linearised at {where} (trim pitch "
        f"{math.degrees(trim.pitch):.3f} deg, thrust {_thrust_label(trim.thrust)})"
    )
    print("eigenvalues (1/s) and the motions in each mode:")
    for m in found:
        lam = m.eigenvalue
        print(f"  {lam.real:+10.4f} {lam.imag:+10.4f}j   {', '.join(m.motions)}")
    for motion, o in osc.items():
        if o:
            print(f"{motion} mode: natural frequency {o['natural_frequency']:.4f} rad/s, "
                  f"damping ratio {o['damping_ratio']:.4f}")  # fmt: skip
    missing = ", ".join(ctrb.missing_motions) or "none"
    print(
        f"controllability rank {ctrb.rank} of {ctrb.n_states}; uncontrollable: "
        f"{missing} ({', '.join(ctrb.missing_states)})"
    )
    print(f"observability from {','.join(sensors)}: rank {obs.rank} of {obs.n_states}; "
          f"unobservable: {', '.join(obs.missing_states) or 'none'}")  # fmt: skip
    return EXIT_OK


def _pose_deg(arg: str, text: str, counts: tuple[int, ...]) -> np.ndarray:
    vals = np.array(_floats(arg, text, counts))
    vals[3:6] = np.radians(vals[3:6])
    if vals.size == 12:
        vals[9:12] = np.radians(vals[9:12])
    return vals


def _cmd_plan(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from ..ocp.planner import InfeasibleRequestError, Planner

    target = _pose_deg("--target", args.target, (6,))
    start = _pose_deg("--start", args.start, (6, 12)) if args.start else None
    _positive("--t-final", args.t_final)
    if args.intervals < 2:
        raise CliInputError(f"argument --intervals: must be at least 2, got {args.intervals}")
    if args.substeps < 1:
        raise CliInputError(f"argument --substeps: must be at least 1, got {args.substeps}")
    if args.objective not in ("energy", "time"):
        raise CliInputError(
            f"argument --objective: expected energy or time, got {args.objective!r}"
        )
    if args.objective == "time" and not args.free_time:
        raise CliInputError("argument --objective: time needs --free-time")
    for name, val in (("--thrust-min", args.thrust_min), ("--thrust-max", args.thrust_max)):
        if not math.isfinite(val):
            raise CliInputError(f"argument {name}: must be finite, got {val}")
    if args.thrust_min > args.thrust_max:
        raise CliInputError(
            f"argument --thrust-min: {args.thrust_min:g} N exceeds "
            f"--thrust-max {args.thrust_max:g} N"
        )
    obstacles = [_floats("--obstacle", o, 4, " (m)") for o in args.obstacle]
    if any(o[3] <= 0 for o in obstacles):
        raise CliInputError("argument --obstacle: the radius must be positive")
    waypoints, fractions = [], []
    for i, wp in enumerate(args.waypoint):
        vals = _floats("--waypoint", wp, (3, 4))
        frac = vals[3] if len(vals) == 4 else (i + 1) / (len(args.waypoint) + 1)
        if not 0 < frac < 1:
            raise CliInputError(
                f"argument --waypoint: the time fraction must be in (0, 1), got {frac}"
            )
        waypoints.append(vals[:3])
        fractions.append(frac)
    window = None
    if args.depth_window:
        zl, zh = _floats("--depth-window", args.depth_window, 2, " (m)")
        if zl >= zh:
            raise CliInputError(f"argument --depth-window: expected zmin < zmax, got {zl:g},{zh:g}")
        window = (zl, zh)
    tol = (0.0, 0.0)
    if args.target_tol:
        pt, at = _floats("--target-tol", args.target_tol, 2)
        if pt < 0 or at < 0:
            raise CliInputError("argument --target-tol: tolerances must be non-negative")
        tol = (pt, math.radians(at))
    if args.end_speed_tol < 0 or not math.isfinite(args.end_speed_tol):
        raise CliInputError(
            f"argument --end-speed-tol: must be non-negative, got {args.end_speed_tol}"
        )
    if args.rate_max is not None and not (math.isfinite(args.rate_max) and args.rate_max > 0):
        raise CliInputError(
            f"argument --rate-max: must be a positive number (N/s), got {args.rate_max}"
        )
    if args.solver not in ("ipopt", "fatrop"):
        raise CliInputError(f"argument --solver: expected ipopt or fatrop, got {args.solver!r}")
    if args.solver == "fatrop" and (args.free_time or args.rate_max is not None):
        raise CliInputError(
            "argument --solver: fatrop needs fixed time and no --rate-max (they couple the "
            "stages); use ipopt"
        )
    _check_out_path("--out", args.out)
    _check_out_path("--plot", args.plot)
    model = _model_from_args(args)
    t_build = time.perf_counter()
    try:
        planner = Planner(
            model,
            intervals=args.intervals,
            t_final=20.0 if args.t_final is None else args.t_final,
            free_time=args.free_time,
            objective=args.objective,
            time_weight=args.time_weight if args.objective == "energy" and args.free_time else 0.0,
            substeps=args.substeps,
            thrust_min=args.thrust_min,
            thrust_max=args.thrust_max,
            rate_max=args.rate_max,
            depth_window=window,
            obstacles=len(obstacles),
            waypoints=fractions,
            target_tolerance=tol,
            end_speed_tolerance=args.end_speed_tol,
            solver=args.solver,
            compiled=args.compiled,
        )
    except InputError as exc:
        raise CliInputError(str(exc)) from None
    build_s = time.perf_counter() - t_build
    try:
        result = planner.solve(target, start, obstacles=obstacles, waypoints=waypoints)
    except InfeasibleRequestError as exc:
        _fail_json(args, "refused", exc.reason, None)
        print(f"{PROG}: cannot plan this: {exc.reason}", file=sys.stderr)
        return EXIT_CANNOT
    if not result.success:
        if args.json:
            summary = result.summary()
            summary["solver_status"] = summary.pop("status")
            print(json.dumps({**summary, "status": "failed", "command": "plan"}))
        print(f"{PROG}: no plan: {result.message}", file=sys.stderr)
        return EXIT_CANNOT
    traj = result.trajectory
    record = {
        "command": " ".join([PROG, *map(shlex.quote, argv)]),
        "model": model.describe(),
        "params": model.params_dict(),
        "current": list(model.params.current) if "current" in model.terms else None,
        "planner": planner.describe(),
        "solver": result.summary(),
        "target": target.tolist(),
        "obstacles": obstacles,
        "waypoints": waypoints,
    }
    written = []
    if args.out:
        traj.to_csv(args.out)
        write_sidecar(args.out, record)
        written.append(args.out)
    if args.plot:
        from ..plotting import plot_plan

        plot_plan(traj, args.plot, obstacles=obstacles, target=target,
                  thrust_bounds=(args.thrust_min, args.thrust_max),
                  title=f"plan to {args.target} ({model.name}), J = {result.cost:.4g}")  # fmt: skip
        write_sidecar(args.plot, record)
        written.append(args.plot)
    if args.json:
        summary = result.summary()
        summary["solver_status"] = summary.pop("status")
        print(json.dumps({**summary, "status": "ok", "command": "plan",
                          **{k: v for k, v in traj.summary().items() if k != "t_final"},
                          "timings": {"build_s": build_s, "solve_s": result.solve_time},
                          "files": written}))  # fmt: skip
    else:
        print(
            f"plan: {result.message}; cost {result.cost:.6g}, T = {result.t_final:.4g} s, "
            f"solve {result.solve_time * 1e3:.0f} ms (build {build_s * 1e3:.0f} ms)"
        )
        for f in written:
            print(f"wrote {f}")
    return EXIT_OK


def _cmd_params(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from ..model.paramfile import params_to_toml

    sys.stdout.write(params_to_toml(_params_from_args(args)))
    return EXIT_OK


def _params_from_args(args: argparse.Namespace) -> Any:
    from ..model.paramfile import load_params
    from ..model.params import VehicleParams

    params = VehicleParams()
    if getattr(args, "params", None):
        try:
            params = load_params(args.params)
        except InputError as exc:
            raise CliInputError(f"argument --params: {exc}") from None
    if getattr(args, "current", None):
        current = _floats("--current", args.current, 3, " (m/s)")
        params = params.replace(current=tuple(current))
    return params


def _build(args: argparse.Namespace, terms: Any) -> Any:
    from ..model.vehicle import build_model

    params = _params_from_args(args)
    try:
        model = build_model(params, terms=terms, kinematics=args.kinematics)
    except InputError as exc:
        msg = str(exc)
        if msg.startswith("kinematics"):
            raise CliInputError(f"argument --kinematics: {msg}") from None
        arg = "--terms" if getattr(args, "terms", None) is not None else "--model"
        raise CliInputError(f"argument {arg}: {msg.removeprefix('terms: ')}") from None
    if getattr(args, "current", None) and "current" not in model.terms:
        raise CliInputError(
            f"argument --current: the {model.name} model has no current term; "
            "use --model full or add current to --terms"
        )
    return model


def _model_from_args(args: argparse.Namespace) -> Any:
    terms: Any = args.model
    if getattr(args, "terms", None) is not None:
        terms = [t.strip() for t in args.terms.split(",") if t.strip()]
        if not terms:
            raise CliInputError("argument --terms: expected at least one term name")
    return _build(args, terms)


def _record(args: argparse.Namespace, model: Any, traj: Any, argv: Sequence[str]) -> dict[str, Any]:
    return {
        "command": " ".join([PROG, *map(shlex.quote, argv)]),
        "model": model.describe(),
        "params": model.params_dict(),
        "current": list(model.params.current) if "current" in model.terms else None,
        "integrator": {k: v for k, v in traj.meta["integrator"].items() if k != "wall_time_s"},
    }


def _write_outputs(
    traj: Any, record: dict[str, Any], csv: str | None, png: str | None, title: str
) -> list[str]:
    written = []
    if csv:
        traj.to_csv(csv)
        write_sidecar(csv, record)
        written.append(csv)
    if png:
        traj.plot(png, title=title)
        write_sidecar(png, record)
        written.append(png)
    return written


def _check_out_path(arg: str, path: str | None) -> None:
    if path is None:
        return
    folder = Path(path).parent
    if not folder.is_dir():
        raise CliInputError(f"argument {arg}: folder {folder} does not exist")
    if Path(path).is_dir():
        raise CliInputError(f"argument {arg}: {path} is a folder, expected a file name")


def _cmd_simulate(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from ..simulation.runner import read_thrust_file, simulate

    _positive("--t-final", args.t_final)
    _positive("--dt", args.dt)
    x0 = _x0_from_cli(_floats("--x0", args.x0, 12)) if args.x0 else None
    _check_out_path("--out", args.out)
    _check_out_path("--plot", args.plot)
    t_build = time.perf_counter()
    model = _model_from_args(args)
    if args.thrust is not None:
        thrust: Any = np.array(_floats("--thrust", args.thrust, model.n_thrusters, " (N)"))
        dt = 0.01 if args.dt is None else args.dt
        t_final = 20.0 if args.t_final is None else args.t_final
    else:
        try:
            thrust, dt, file_x0 = read_thrust_file(args.thrust_file, args.dt)
        except InputError as exc:
            raise CliInputError(str(exc)) from None
        if thrust.shape[1] != model.n_thrusters:
            raise CliInputError(
                f"argument --thrust-file: has {thrust.shape[1]} thrust columns, "
                f"the model has {model.n_thrusters} thrusters"
            )
        if x0 is None:
            x0 = file_x0
        t_final = None
        if args.t_final is not None:
            raise CliInputError(
                "argument --t-final: not allowed with --thrust-file (the run ends at its last t)"
            )
    from ..simulation.runner import steps_for

    if t_final is not None:
        try:
            steps_for(t_final, dt)
        except InputError as exc:
            raise CliInputError(f"argument --t-final: {exc}") from None
    build_s = time.perf_counter() - t_build
    t_sim = time.perf_counter()
    try:
        traj = simulate(model, thrust, t_final=t_final, dt=dt, x0=x0, compiled=_compiled(args))
    except SimulationError as exc:
        _fail_json(args, "numerical_failure", str(exc), exc.time)
        raise
    sim_s = time.perf_counter() - t_sim
    t_write = time.perf_counter()
    record = _record(args, model, traj, argv)
    title = f"{model.name}, thrust {_thrust_label(traj.thrust[0])}"
    written = _write_outputs(traj, record, args.out, args.plot, title)
    write_s = time.perf_counter() - t_write
    if args.json:
        out = {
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
        print(json.dumps(out))
    else:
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


def _thrust_label(f: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in f) + "] N"


def _compiled(args: argparse.Namespace) -> bool | None:
    return False if args.no_compile else None


def _fail_json(args: argparse.Namespace, status: str, message: str, t: float | None) -> None:
    if getattr(args, "json", False):
        print(json.dumps({"status": status, "message": message, "time": t}))


def _cmd_cases(args: argparse.Namespace, argv: Sequence[str]) -> int:
    from ..model.vehicle import PRESETS
    from ..plotting import plot_comparison
    from ..simulation.runner import PAPER_CASES, simulate, steps_for

    _positive("--t-final", args.t_final)
    _positive("--dt", args.dt)
    try:
        steps_for(args.t_final, args.dt)
    except InputError as exc:
        raise CliInputError(f"argument --t-final: {exc}") from None
    presets = args.model or list(CASE_MODELS)
    for name in presets:
        if name not in PRESETS:
            raise CliInputError(
                f"argument --model: unknown model {name!r}; expected one of {', '.join(PRESETS)}"
            )
    if args.kinematics not in ("euler", "quaternion"):
        raise CliInputError(
            f"argument --kinematics: expected euler or quaternion, got {args.kinematics!r}"
        )
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise CliInputError(f"argument --out-dir: {out_dir} exists and is not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    by_case: dict[str, dict[str, Any]] = {case: {} for case in PAPER_CASES}
    for preset in presets:
        model = _build(args, preset)
        for case, thrust in PAPER_CASES.items():
            try:
                traj = simulate(
                    model, thrust, t_final=args.t_final, dt=args.dt, compiled=_compiled(args)
                )
            except SimulationError as exc:
                _fail_json(args, "numerical_failure", f"{case} {preset}: {exc}", exc.time)
                raise
            stem = out_dir / f"{case}_{preset}"
            record = _record(args, model, traj, argv)
            record["case"] = {"name": case, "thrust": list(thrust), "section": "6.2"}
            title = f"{case} {_thrust_label(np.array(thrust))}, {model.name} model"
            files = _write_outputs(
                traj, record, f"{stem}.csv", None if args.no_plot else f"{stem}.png", title
            )
            s = traj.summary()
            rows.append(
                {"case": case, "model": preset, "thrust": list(thrust), **s, "files": files}
            )
            by_case[case][preset] = traj
    if len(presets) > 1 and not args.no_plot:
        command = " ".join([PROG, *map(shlex.quote, argv)])
        for case, trajs in by_case.items():
            png = out_dir / f"{case}_compare.png"
            label = _thrust_label(np.array(PAPER_CASES[case]))
            plot_comparison(trajs, png, title=f"{case} {label}: {', '.join(trajs)} models")
            write_sidecar(png, {"command": command, "case": case, "models": list(trajs)})
    elapsed = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"status": "ok", "command": "cases", "runs": rows, "elapsed_s": elapsed}))
        return EXIT_OK
    print(f"The paper's thrust cases (section 6.2), {args.t_final:g} s, dt = {args.dt:g} s")
    head = (
        f"{'case':6s} {'model':10s} {'thrust (N)':18s} {'x (m)':>9s} {'y (m)':>9s} "
        f"{'z (m)':>9s} {'roll':>8s} {'pitch':>8s} {'yaw':>8s} {'speed (m/s)':>12s}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        x, y, z = r["position"]
        roll, pitch, yaw = np.degrees(r["attitude"])
        print(
            f"{r['case']:6s} {r['model']:10s} {_thrust_label(np.array(r['thrust']))[:-2]:18s} "
            f"{x:9.2f} {y:9.2f} {z:9.2f} {roll:8.2f} {pitch:8.2f} {yaw:8.2f} {r['speed']:12.3f}"
        )
    print("(angles in degrees, wrapped to (-180, 180]; z is down)")
    print(f"wrote {len(rows)} CSV{'s' if len(rows) != 1 else ''} "
          f"{'' if args.no_plot else 'and figures '}to {out_dir}/")  # fmt: skip
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (never raises on bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _build_parser()
    try:
        args = parser.parse_args(_join_values(argv, _value_options(parser)))
        if args.command is None:
            parser.print_help()
            return EXIT_INPUT
        handler = {
            "simulate": _cmd_simulate,
            "cases": _cmd_cases,
            "linearize": _cmd_linearize,
            "plan": _cmd_plan,
            "params": _cmd_params,
        }[args.command]
        return handler(args, argv)
    except CliInputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SimulationError as exc:
        print(f"{PROG}: numerical failure: {exc}", file=sys.stderr)
        return EXIT_NUMERICAL
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """Console-script entry point."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into head: not an error of ours
        code = 0
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
    sys.exit(code)
