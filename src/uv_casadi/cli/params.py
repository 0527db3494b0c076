"""``uv-casadi params``: the vehicle's complete parameter file (TOML)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .common import EXIT_OK, Command
from .vehicle import params_from_args

__all__ = ["COMMAND", "execute", "flags"]


def flags(args: argparse.Namespace) -> dict[str, str]:
    """None of its own: a parameter file's errors are ``--params``'s (see :mod:`.vehicle`)."""
    return {}


def execute(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the default vehicle's parameter file, or ``--params FILE`` resolved, in full."""
    from ..model.paramfile import params_to_toml

    sys.stdout.write(params_to_toml(params_from_args(args)))
    return EXIT_OK


COMMAND = Command(execute=execute, flags=flags)
