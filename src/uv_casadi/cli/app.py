"""The ``uv-casadi`` command line: :func:`main` (returns the exit code) and :func:`run`.

Angles on the command line are degrees (rates deg/s); files and the Python
API are SI and radians.  Exit codes: 0 success; 2 bad input (one line on
stderr naming the argument); 1 numerical failure (non-finite state, Euler
singularity: the message says when); 3 a request that cannot be met.  With
``--json`` a failure also prints one JSON object on stdout: ``{"status":
..., "argument": ..., "message": ..., "exit_code": N}``.

The parser is :mod:`.parser`; each subcommand is a module (:mod:`.simulate`,
:mod:`.cases`, :mod:`.linearize`, :mod:`.plan`, :mod:`.params`) whose
``COMMAND`` runs it and names the flags of the library's arguments.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from ..errors import InputError, SimulationError
from . import cases, identify, linearize, mpc, params, plan, simulate, sweep
from .common import (
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    PROG,
    Command,
    CommandError,
    NumericalFailureError,
    usage_error,
)
from .output import print_json
from .parser import build_command_line

__all__ = ["COMMANDS", "main", "run"]

COMMANDS: dict[str, Command] = {
    "simulate": simulate.COMMAND,
    "cases": cases.COMMAND,
    "linearize": linearize.COMMAND,
    "plan": plan.COMMAND,
    "params": params.COMMAND,
    "sweep": sweep.COMMAND,
    "mpc": mpc.COMMAND,
    "identify": identify.COMMAND,
}
"""The subcommands, by name, as the parser declares them."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (never raises on bad input).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 success, 2 bad input, 1 numerical failure, 3 a request that cannot be
        met; 0 after ``--help`` or ``--version``.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    wants_json = "--json" in argv  # until the parser has said
    command_line = build_command_line()
    try:
        try:
            args = command_line.parse(argv)
        except SystemExit as exc:  # --help, --version
            return exc.code if isinstance(exc.code, int) else 0
        if args.command is None:
            command_line.parser.print_help()
            return EXIT_INPUT
        wants_json = bool(getattr(args, "json", False))
        command = COMMANDS[args.command]
        try:
            return command.execute(args, argv)
        except InputError as exc:  # the library's check, named by the command's flags
            flags = command.flags(args)
            raise usage_error(exc, flags, in_radians=command.in_radians) from None
        except SimulationError as exc:
            raise NumericalFailureError(str(exc), time=exc.time) from None
    except CommandError as exc:
        if wants_json:
            print_json(exc.report())
        print(exc.line(), file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def run() -> None:
    """Console-script entry point: ``sys.exit(main())``."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into head: not an error of ours
        code = 0
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
    sys.exit(code)
