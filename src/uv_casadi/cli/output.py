"""What the commands write: files with their JSON sidecars, and the one JSON object.

Every CSV or figure a command writes gets a ``.json`` sidecar (see
:func:`uv_casadi.files.write_sidecar`) whose record :func:`sidecar_record`
builds, the same way for every command: the command line, then the model
(its terms, parameters and current), then what the command adds (the
integrator, the planner and solver, the case).  Files are written whole or
not at all (the library writes them atomically; :func:`csv_stream` a file
written piece by piece); their paths are checked before any work
(:func:`~.common.check_outputs`), and a write that fails all the same names
its flag (:func:`write_error`).
"""

from __future__ import annotations

import json
import os
import shlex
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import IO, Any

from ..errors import InputError
from ..files import write_sidecar
from .common import PROG, UsageError

__all__ = [
    "FilePath",
    "check_animation",
    "command_line",
    "csv_stream",
    "print_json",
    "sidecar_record",
    "write_error",
    "write_with_sidecar",
]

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


def check_animation(flag: str, path: FilePath | None) -> None:
    """An animation file's suffix (``.gif``, or ``.mp4`` with ffmpeg there), before any work.

    Raises
    ------
    UsageError
        Naming ``flag``: another suffix, or ``.mp4`` without ffmpeg
        (:func:`uv_casadi.plotting.check_animation_path`).
    """
    if path is None:
        return
    from ..plotting import check_animation_path

    try:
        check_animation_path(path)
    except InputError as exc:
        raise UsageError.for_flag(flag, exc.detail) from None


def write_error(flag: str, path: FilePath, exc: InputError | OSError) -> UsageError:
    """A write that failed although its path was checked before any work, naming ``flag``.

    (A disk full, a folder removed or made read-only since: the paths were
    checked by :func:`~.common.check_outputs`.)
    """
    if isinstance(exc, InputError):  # the path went bad since it was checked
        return UsageError.for_flag(flag, exc.detail)
    return UsageError.for_flag(flag, f"{path}: not written ({exc.strerror or exc})")


def write_with_sidecar(
    path: FilePath,
    write: Callable[[FilePath], object] | None,
    record: dict[str, Any],
    *,
    flag: str | None = None,
) -> str:
    """``write(path)``, then the sidecar ``path.json`` holding ``record``; returns ``str(path)``.

    Parameters
    ----------
    path : path-like
    write : callable or None
        ``write(path)`` writes the file (atomically); None when it is written
        already (streamed by :func:`csv_stream`), for the sidecar alone.
    record : dict
        The sidecar's record (:func:`sidecar_record`).
    flag : str, optional
        The flag that named ``path``: a write that fails all the same is a
        :class:`~.common.UsageError` naming it (:func:`write_error`), not a
        traceback.
    """
    try:
        if write is not None:
            write(path)
        write_sidecar(path, record)
    except (InputError, OSError) as exc:
        if flag is None:
            raise
        raise write_error(flag, path, exc) from None
    return str(path)


@contextmanager
def csv_stream(path: FilePath, flag: str) -> Iterator[IO[str]]:
    """A text file written piece by piece, atomically: renamed over ``path`` at the end.

    On an exception (or Ctrl-C, SIGTERM) the temporary file is removed and
    ``path`` is untouched.  A failure of the file itself (opening, writing,
    renaming) is a :class:`~.common.UsageError` naming ``flag``; the body's
    :class:`~uv_casadi.errors.InputError` (the library's, about its
    arguments) passes through as it is.
    """
    from ..files import atomic_path

    from_body = False
    try:
        with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
            try:
                yield fh
            except InputError:
                from_body = True
                raise
    except (InputError, OSError) as exc:
        if from_body:
            raise
        raise write_error(flag, path, exc) from None


def print_json(data: dict[str, Any]) -> None:
    """The command's one JSON object, on one line of stdout."""
    print(json.dumps(data))
