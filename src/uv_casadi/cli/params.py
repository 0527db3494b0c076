"""``uv-casadi params``: the vehicle's parameter file (TOML), or its vector ``p``.

Without ``--vector`` it prints the complete parameter file of the default
vehicle (or of ``--params FILE``, resolved).  With ``--vector`` it prints the
same vehicle as the vector ``p`` (:meth:`~uv_casadi.VehicleParams.to_vector`),
the run-time input of every model Function, so that one compiled model serves
every vehicle: one row per entry, in the order of
:func:`~uv_casadi.model.parameter_layout`, with its index, name (the file's
``table.key``, indexed for vectors), SI unit and value (``repr`` precision;
``inf``/``-inf`` for an unbounded thrust).  ``--json`` prints the rows as one
object, the infinite thrust bounds as the strings ``"inf"`` and ``"-inf"``
(strict JSON has no infinity).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

from .common import EXIT_OK, Command, UsageError
from .output import print_json
from .vehicle import params_from_args

__all__ = ["COMMAND", "execute", "flags", "json_value", "vector_rows", "vector_table"]

COLUMNS = ("index", "name", "unit", "value")
"""The columns of the ``--vector`` table, as the header names them."""


def flags(args: argparse.Namespace) -> dict[str, str]:
    """None of its own: a parameter file's errors are ``--params``'s (see :mod:`.vehicle`)."""
    return {}


def json_value(value: float) -> float | str:
    """A value for strict JSON: ``inf`` and ``-inf`` as the strings ``"inf"``, ``"-inf"``."""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def vector_rows(params: Any) -> list[dict[str, Any]]:
    """The rows ``{"index", "name", "unit", "value"}`` of a vehicle's vector ``p``."""
    from ..model import parameter_layout

    return parameter_layout(params.n_thrusters).describe(params.to_vector())


def vector_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as an aligned table, a header line first; values as ``repr`` prints them."""
    cells = [COLUMNS] + [
        (str(r["index"]), r["name"], r["unit"], repr(float(r["value"]))) for r in rows
    ]
    widths = [max(len(line[i]) for line in cells) for i in range(len(COLUMNS) - 1)]
    lines = [
        "  ".join([index.rjust(widths[0]), name.ljust(widths[1]), unit.ljust(widths[2]), value])
        for index, name, unit, value in cells
    ]
    return "\n".join(lines) + "\n"


def execute(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Print the vehicle's parameter file, or with ``--vector`` its vector ``p``.

    Raises
    ------
    UsageError
        On a bad ``--params`` file, or ``--json`` without ``--vector``.
    """
    if args.json and not args.vector:
        raise UsageError.for_flag(
            "--json", "needs --vector (without it, params prints the TOML file)"
        )
    params = params_from_args(args)
    if not args.vector:
        from ..model.paramfile import params_to_toml

        sys.stdout.write(params_to_toml(params))
        return EXIT_OK
    rows = vector_rows(params)
    if args.json:
        layout = [{**r, "value": json_value(r["value"])} for r in rows]
        print_json({"command": "params", "layout": layout, "size": len(rows)})
    else:
        sys.stdout.write(vector_table(rows))
    return EXIT_OK


COMMAND = Command(execute=execute, flags=flags)
