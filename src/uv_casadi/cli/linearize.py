"""``uv-casadi linearize``: the exact linear model at rest or in trimmed cruise."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from .common import EXIT_OK, Command, RequestNotMetError, thrust_label
from .output import print_json
from .vehicle import model_flags, model_from_args

__all__ = ["COMMAND", "execute", "flags"]

FLAGS = {"speed": "--speed", "sensors": "--sensors"}
"""The arguments of :func:`~uv_casadi.analysis.trim.trim_cruise` and
:func:`~uv_casadi.analysis.linearisation.observability` -> their flags."""


def flags(args: argparse.Namespace) -> dict[str, str]:
    """:data:`FLAGS` and the model's."""
    return {**FLAGS, **model_flags(args)}


def execute(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Trim, linearise, and report the modes, controllability and observability."""
    from ..analysis.linearisation import (
        controllability,
        linearize,
        modes,
        observability,
        oscillation,
    )
    from ..analysis.trim import trim_cruise

    model = model_from_args(args)
    sensors = [s.strip() for s in args.sensors.split(",") if s.strip()]
    trim = trim_cruise(model, args.speed)
    if not trim.success:
        raise RequestNotMetError(
            trim.message, heading=f"cannot cruise at {args.speed:g} m/s", status="refused"
        )
    sys_ = linearize(model, trim.state, trim.thrust)
    obs = observability(sys_, sensors)
    ctrb = controllability(sys_)
    found = modes(sys_)
    osc: dict[str, dict[str, float] | None] = {}
    for motion in ("roll", "pitch"):
        try:
            wn, zeta = oscillation(sys_, motion)
            osc[motion] = {"natural_frequency": wn, "damping_ratio": zeta}
        except InputError:  # no oscillatory mode of that motion
            osc[motion] = None
    if args.json:
        print_json(
            {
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
                    {
                        "eigenvalue": [m.eigenvalue.real, m.eigenvalue.imag],
                        "motions": list(m.motions),
                    }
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
        )
        return EXIT_OK
    where = "rest" if args.speed == 0 else f"cruise U = {args.speed:g} m/s"
    print(
        f"{model.name} model linearised at {where} (trim pitch "
        f"{math.degrees(trim.pitch):.3f} deg, thrust {thrust_label(trim.thrust)})"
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


COMMAND = Command(execute=execute, flags=flags)
