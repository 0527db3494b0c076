"""What every command shares: the errors and their exit codes, flag tables, value parsing.

A command reports a failure by raising a :class:`CommandError`;
:func:`uv_casadi.cli.main` prints its one line on stderr (and its JSON object
on stdout with ``--json``) and returns its exit code:

==========================  =====  ==================================================
error                       exit   when
==========================  =====  ==================================================
:class:`UsageError`         2      bad input: the line names the flag
:class:`NumericalFailureError`   1      the state became non-finite (the line says when)
:class:`RequestNotMetError`      3      refused for a stated reason, infeasible, not
                                   converged
==========================  =====  ==================================================

The library validates its own arguments and raises
:class:`~uv_casadi.errors.InputError` naming the *Python* argument
(``exc.argument == "dt"``); :func:`usage_error` turns it into the command
line's terms through the command's table of flags (``{"dt": "--dt"}``).  What
only the command line knows (text to numbers, counts of comma-separated
values, degrees, output paths, combinations of flags) is checked here.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = [
    "EXIT_CANNOT",
    "EXIT_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_NUMERICAL",
    "EXIT_OK",
    "PLOT_SUFFIXES",
    "PROG",
    "Command",
    "CommandError",
    "NumericalFailureError",
    "RequestNotMetError",
    "UsageError",
    "check_out_dir",
    "check_outputs",
    "floats",
    "state_from_degrees",
    "thrust_label",
    "usage_error",
]

PROG = "uv-casadi"
EXIT_OK, EXIT_NUMERICAL, EXIT_INPUT, EXIT_CANNOT = 0, 1, 2, 3
EXIT_INTERRUPTED = 130


class CommandError(Exception):
    """A failure to report: one line on stderr, one JSON object with ``--json``.

    Parameters
    ----------
    message : str
        What went wrong, one line.
    argument : str, optional
        The flag it concerns (``"--dt"``), when there is one.
    details : mapping, optional
        Further entries of the JSON report (after ``status``).

    Attributes
    ----------
    exit_code : int
    status : str
        The report's ``"status"``.
    heading : str
        What precedes the message on stderr (``"error"``).
    """

    exit_code = EXIT_INPUT
    status = "error"
    heading = "error"

    def __init__(
        self,
        message: str,
        *,
        argument: str | None = None,
        details: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.argument = argument
        self.details = dict(details or {})

    def line(self) -> str:
        """The line for stderr: ``uv-casadi: <heading>: <message>``."""
        return f"{PROG}: {self.heading}: {self.message}"

    def report(self) -> dict[str, Any]:
        """The JSON object for stdout (``status``, ``argument``, ``message``, ``exit_code``)."""
        return {
            "status": self.status,
            **self.details,
            "argument": self.argument,
            "message": self.message,
            "exit_code": self.exit_code,
        }


class UsageError(CommandError):
    """Bad input (exit 2); the message names the flag: ``argument --dt: must be ...``."""

    @classmethod
    def for_flag(cls, flag: str, detail: str) -> UsageError:
        """``argument <flag>: <detail>``, with ``argument`` set to ``flag``."""
        return cls(f"argument {flag}: {detail}", argument=flag)


class NumericalFailureError(CommandError):
    """The state became non-finite, or met the Euler singularity (exit 1)."""

    exit_code = EXIT_NUMERICAL
    status = "numerical_failure"
    heading = "numerical failure"

    def __init__(self, message: str, *, time: float | None) -> None:
        super().__init__(message, details={"time": time})


class RequestNotMetError(CommandError):
    """A request that cannot be met (exit 3): refused, infeasible or not converged.

    Parameters
    ----------
    message : str
    heading : str
        What precedes the message on stderr (``"cannot plan this"``).
    status : str
        ``"refused"`` (before solving) or ``"failed"`` (solved, no solution).
    details : mapping, optional
        Further entries of the JSON report (the solver's summary).
    """

    exit_code = EXIT_CANNOT

    def __init__(
        self,
        message: str,
        *,
        heading: str,
        status: str,
        details: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(message, details=details)
        self.heading = heading
        self.status = status


@dataclass(frozen=True)
class Command:
    """One subcommand: what runs it and how its Python arguments are named on the line.

    Attributes
    ----------
    execute : callable
        ``execute(args, argv) -> exit code``; raises :class:`CommandError` or
        lets the library's :class:`~uv_casadi.errors.InputError` through.
    flags : callable
        ``flags(args) -> {python argument: flag}``, the table that names the
        flag of an :class:`~uv_casadi.errors.InputError` from the library.
    in_radians : frozenset of str
        The Python arguments whose angles the command converted from the
        degrees typed (``x0``, ``target``): the library's message shows them
        in radians, and :func:`usage_error` says so.
    """

    execute: Callable[[Any, Sequence[str]], int]
    flags: Callable[[Any], Mapping[str, str]]
    in_radians: frozenset[str] = frozenset()


def usage_error(
    exc: InputError,
    flags: Mapping[str, str],
    *,
    fallback: str | None = None,
    in_radians: Collection[str] = (),
) -> UsageError:
    """The library's :class:`~uv_casadi.errors.InputError` in the command line's terms.

    Parameters
    ----------
    exc : InputError
        Names the Python argument (``exc.argument``) and what is wrong with it
        (``exc.detail``), and where the value came from (``exc.source``), if
        not from the caller.
    flags : mapping
        Python argument -> flag (``{"dt": "--dt"}``).
    fallback : str, optional
        The flag for an argument the table does not name (e.g. every key of a
        parameter file is ``--params``); the whole message follows it then.
    in_radians : collection of str, optional
        Arguments typed in degrees and passed in radians: their message ends
        with ``(angles in radians)``, since the values it quotes are the
        converted ones.

    Returns
    -------
    UsageError
        ``argument --dt: must be a positive finite number (s), got -1.0``; the
        library's message as it is when no flag is known.
    """
    argument = exc.argument
    source = getattr(exc, "source", None)
    flag = flags.get(argument)
    note = " (angles in radians)" if argument in in_radians else ""
    if flag is not None:
        detail = exc.detail if source is None else f"{source}: {exc.detail}"
        return UsageError.for_flag(flag, detail + note)
    if fallback is not None:
        return UsageError.for_flag(fallback, str(exc) + note)
    return UsageError(str(exc) + note)


_ARGPARSE_FLAG = re.compile(
    r"^(?:argument |the following arguments are required: |one of the arguments "
    r"|unrecognized arguments: )([^:,\s]+)"
)


def argparse_usage_error(message: str) -> UsageError:
    """An error of :mod:`argparse` (``argument --dt: invalid float value: 'abc'``).

    Its flag (the first, when it names several) is read from the start of
    argparse's message: ``argument --dt:``, ``the following arguments are
    required: --target``, ``one of the arguments --thrust --thrust-file is
    required``, ``unrecognized arguments: --bogus``.
    """
    found = _ARGPARSE_FLAG.match(message)
    flag = found.group(1).split("/")[0] if found else None
    return UsageError(message, argument=flag)


# -- values -------------------------------------------------------------------------


def floats(
    flag: str, text: str, count: int | tuple[int, ...] | None = None, unit: str = ""
) -> list[float]:
    """Comma-separated finite numbers.

    Parameters
    ----------
    flag : str
        The flag, for the message.
    text : str
        As typed (``"-5,0,0"``).
    count : int or tuple of int, optional
        The admitted numbers of values; any number when None.
    unit : str, optional
        For the message (``" (m/s)"``).

    Raises
    ------
    UsageError
        On a wrong count, a part that is not a number, or a non-finite one.
    """
    parts = [p.strip() for p in text.split(",")]
    if count is not None:
        counts = (count,) if isinstance(count, int) else count
        if len(parts) not in counts:
            want = " or ".join(str(c) for c in counts)
            raise UsageError.for_flag(
                flag, f"expected {want} comma-separated numbers{unit}, got {len(parts)}"
            )
    values = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise UsageError.for_flag(flag, f"{p!r} is not a number") from None
        if not math.isfinite(v):
            raise UsageError.for_flag(flag, f"values must be finite, got {p!r}")
        values.append(v)
    return values


def state_from_degrees(flag: str, text: str, counts: tuple[int, ...] = (12,)) -> np.ndarray:
    """A pose (6 values) or a state (12) typed in degrees, in radians.

    Parameters
    ----------
    flag, text : str
        As for :func:`floats`.
    counts : tuple of int
        ``(12,)`` for a state x,y,z,roll,pitch,yaw,u,v,w,p,q,r (m, deg, m/s,
        deg/s); ``(6,)`` for a pose; ``(6, 12)`` for either.

    Returns
    -------
    numpy.ndarray, shape (6,) or (12,)
        The angles (entries 3-5) and the rates (9-11) in radians.
    """
    values = np.array(floats(flag, text, counts))
    values[3:6] = np.radians(values[3:6])
    if values.size == 12:
        values[9:12] = np.radians(values[9:12])
    return values


PLOT_SUFFIXES = (".png", ".pdf", ".svg")
"""The formats of a figure, chosen by its file's suffix (any case), as
:func:`uv_casadi.plotting.save_figure` writes them."""


def _checked_path(flag: str, path: str | os.PathLike[str], what: str = "") -> Path:
    """:func:`~uv_casadi.files.check_output_path` in the command line's terms (``flag``)."""
    from ..files import check_output_path

    try:
        return check_output_path(path, argument=flag)
    except InputError as exc:
        raise UsageError.for_flag(flag, what + exc.detail) from None


def check_outputs(
    outputs: Sequence[tuple[str, str | None]], *, figures: Collection[str] = ("--plot",)
) -> list[Path]:
    """Every file a run will write, checked before any work; nothing written if one is bad.

    Each file and its ``.json`` sidecar must be writable where it is
    (:func:`~uv_casadi.files.check_output_path`: the folder exists and is
    writable; not a folder, a device, a FIFO or a socket, nor under
    ``/proc``, ``/sys`` or ``/dev``; a symbolic link is written through),
    a figure's suffix must name its format (:data:`PLOT_SUFFIXES`), and no two
    of the files (sidecars included) may be the same file.

    Parameters
    ----------
    outputs : sequence of (flag, path or None)
        In the order the command writes them (``[("--out", ...), ("--plot",
        ...)]``); a None path is not written.
    figures : collection of str, optional
        The flags whose files are figures (their suffix names the format).

    Returns
    -------
    list of pathlib.Path
        The real paths the files (then their sidecars) will replace.

    Raises
    ------
    UsageError
        Naming the flag of the first bad file (for a clash, the later flag).
    """
    from ..files import sidecar_path

    claimed: dict[Path, str] = {}

    def claim(flag: str, real: Path, role: str, name: str) -> None:
        if real in claimed:
            raise UsageError.for_flag(
                flag,
                f"{name} would be written as {role} and as {claimed[real]}; "
                "each output needs a file of its own",
            )
        claimed[real] = role

    for flag, path in outputs:
        if path is None:
            continue
        claim(flag, _checked_path(flag, path), f"{flag}'s file", str(path))
        if flag in figures and Path(path).suffix.lower() not in PLOT_SUFFIXES:
            suffix = Path(path).suffix
            raise UsageError.for_flag(
                flag,
                f"{path}: the suffix names the figure's format: "
                f"{', '.join(PLOT_SUFFIXES[:-1])} or {PLOT_SUFFIXES[-1]}, got "
                + (repr(suffix) if suffix else "none"),
            )
        side = sidecar_path(path)  # a name of its own: checked above
        claim(flag, _checked_path(flag, side, "sidecar "), f"{flag}'s sidecar", str(side))
    return list(claimed)


def check_out_dir(flag: str, path: str, names: Iterable[str]) -> Path:
    """An output folder (made if missing) and the files ``names`` in it, checked before any work.

    The folder is a folder, or can be made (its nearest existing ancestor is
    a writable folder); nothing under ``/proc``, ``/sys`` or ``/dev``; each
    file of ``names`` and its sidecar as for :func:`check_outputs`.

    Returns
    -------
    pathlib.Path
        The folder's real path.

    Raises
    ------
    UsageError
        Naming ``flag``.
    """
    from ..files import PSEUDO_FILESYSTEMS

    dest = Path(os.path.realpath(path or "."))
    for root in PSEUDO_FILESYSTEMS:
        if dest == Path(root) or Path(root) in dest.parents:
            raise UsageError.for_flag(flag, f"{path}: is under {root}, not a place for files")
    if dest.exists():
        if not dest.is_dir():
            raise UsageError.for_flag(flag, f"{path}: exists and is not a folder")
        if not os.access(dest, os.W_OK | os.X_OK):
            raise UsageError.for_flag(flag, f"{path}: the folder is not writable")
        check_outputs([(flag, str(Path(path) / name)) for name in names])
        return dest
    ancestor = dest.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise UsageError.for_flag(flag, f"{path}: cannot be made, {ancestor} is not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise UsageError.for_flag(flag, f"{path}: cannot be made, {ancestor} is not writable")
    return dest


def thrust_label(thrust: Any) -> str:
    """``[14, 21, 33, 22] N``."""
    return "[" + ", ".join(f"{v:g}" for v in np.asarray(thrust, dtype=float)) + "] N"
