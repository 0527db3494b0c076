"""What the commands write: files with their JSON sidecars, and the one JSON object.

Every CSV or PNG a command writes gets a ``.json`` sidecar (see
:func:`uv_casadi.files.write_sidecar`) whose record :func:`sidecar_record`
builds, the same way for every command: the command line, then the model
(its terms, parameters and current), then what the command adds (the
integrator, the planner and solver, the case).  Files are written whole or
not at all (the library writes them atomically).
"""

from __future__ import annotations

import json
import os
import shlex
from collections.abc import Callable, Sequence
from typing import Any

from ..files import write_sidecar
from .common import PROG

__all__ = ["FilePath", "command_line", "print_json", "sidecar_record", "write_with_sidecar"]

FilePath = str | os.PathLike[str]


def command_line(argv: Sequence[str]) -> str:
    """The command as typed, quoted for a shell: ``uv-casadi simulate --thrust ...``."""
    return " ".join([PROG, *map(shlex.quote, argv)])


def sidecar_record(argv: Sequence[str], model: Any = None, **sections: Any) -> dict[str, Any]:
    """The record of what produced a file, for its sidecar.

    Parameters
    ----------
    argv : sequence of str
        The command line (without the program name).
    model : VehicleModel, optional
        The model the file comes from: adds ``model`` (preset, terms,
        kinematics), ``params`` (every parameter, resolved) and ``current``
        (N, E, D in m/s, or None when the model has no current term).
    **sections
        What the command adds, in order (``integrator=...``, ``planner=...``).

    Returns
    -------
    dict
        ``command`` first, then the model's entries, then ``sections``;
        :func:`~uv_casadi.files.write_sidecar` adds the file name and the
        package version.
    """
    record: dict[str, Any] = {"command": command_line(argv)}
    if model is not None:
        record["model"] = model.describe()
        record["params"] = model.params_dict()
        record["current"] = list(model.params.current) if "current" in model.terms else None
    record.update(sections)
    return record


def write_with_sidecar(
    path: FilePath, write: Callable[[FilePath], object], record: dict[str, Any]
) -> str:
    """``write(path)``, then the sidecar ``path.json`` holding ``record``; returns ``str(path)``."""
    write(path)
    write_sidecar(path, record)
    return str(path)


def print_json(data: dict[str, Any]) -> None:
    """The command's one JSON object, on one line of stdout."""
    print(json.dumps(data))
