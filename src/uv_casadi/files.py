"""File helpers: atomic writes, JSON sidecars, thrust files.

Files are written whole or not at all: content goes to a temporary name in
the destination's folder, then :func:`os.replace` renames it, so an
interrupted run never leaves a truncated CSV, PNG or JSON.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from .errors import InputError

__all__ = [
    "atomic_path",
    "check_output_path",
    "read_csv_table",
    "write_json_atomic",
    "write_sidecar",
]


PSEUDO_FILESYSTEMS = ("/proc", "/sys", "/dev")
"""Folders whose files are not data: nothing is written under them."""


def check_output_path(path: str | os.PathLike[str], argument: str = "path") -> Path:
    """The file a write will replace, checked before any work: its resolved target.

    A symbolic link is followed (the write goes to its target and the link
    stays).  Refused, naming ``argument``: a folder that does not exist or is
    not writable, a path that is a folder, a device, a FIFO or a socket, and
    anything under ``/proc``, ``/sys`` or ``/dev``.

    Returns
    -------
    pathlib.Path
        The real path the write will replace.
    """
    given = Path(path)
    if str(given) in ("", "."):
        raise InputError(argument, f"must name a file, got {str(path)!r}")
    dest = Path(os.path.realpath(given))
    for root in PSEUDO_FILESYSTEMS:
        if dest == Path(root) or Path(root) in dest.parents:
            raise InputError(argument, f"{given}: is under {root}, not a place for files")
    if dest.exists() or dest.is_symlink():
        mode = dest.stat().st_mode if dest.exists() else 0
        if stat.S_ISDIR(mode):
            raise InputError(argument, f"{given}: is a folder, expected a file name")
        if dest.exists() and not stat.S_ISREG(mode):
            kind = (
                "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a file"
            )  # fmt: skip
            raise InputError(argument, f"{given}: is {kind}, not a regular file; nothing written")
    folder = dest.parent
    if not folder.is_dir():
        raise InputError(argument, f"{given}: cannot be written, folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(argument, f"{given}: cannot be written, folder {folder} is not writable")
    return dest


@contextmanager
def _removed_on_sigterm(path: Path) -> Iterator[None]:
    """While writing ``path``, SIGTERM unwinds like Ctrl-C (so the temporary file goes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous not in (signal.SIG_DFL, None):
        yield  # someone else handles SIGTERM: leave it to them
        return

    def terminate(signum: int, frame: Any) -> None:
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    On an exception, Ctrl-C or SIGTERM the temporary file is removed and
    ``path`` is untouched.  ``path`` is checked first
    (:func:`check_output_path`); a symbolic link is written through to its
    target.
    """
    dest = check_output_path(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{dest.name}.", suffix=suffix or dest.suffix, dir=dest.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        with _removed_on_sigterm(tmp_path):
            yield tmp_path
            os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
            os.replace(tmp_path, dest)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | os.PathLike[str], writer: Callable[[IO[str]], object]) -> None:
    """Write a text file atomically through ``writer(file)``."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        writer(fh)


def write_json_atomic(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON, atomically."""
    text = json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n"

    def write(fh: IO[str]) -> None:
        fh.write(text)

    write_text_atomic(path, write)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """``out.csv`` -> ``out.csv.json``: the record of what produced a file."""
    p = Path(path)
    return p.with_name(p.name + ".json")


def write_sidecar(path: str | os.PathLike[str], record: dict[str, Any]) -> Path:
    """Write the JSON sidecar of ``path`` (package version added) and return its path."""
    from . import __version__

    data = {"file": Path(path).name, "package": "uv_casadi", "version": __version__, **record}
    side = sidecar_path(path)
    write_json_atomic(side, data)
    return side


def read_csv_table(
    path: str | os.PathLike[str], *, argument: str = "path"
) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header row into columns.

    Parameters
    ----------
    path : path-like
    argument : str, optional
        The argument that named the file, for error messages (default ``"path"``).

    Raises
    ------
    InputError
        When the file cannot be read, has no header, a ragged or non-numeric
        row, or no data rows.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(argument, f"{p}: cannot read it ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise InputError(
            argument, f"{p}: is not a text file (byte {exc.start} is not UTF-8)"
        ) from None
    # keep each line's number in the file for messages (comments and blanks are skipped)
    lines = [
        (i, ln)
        for i, ln in enumerate(text.splitlines(), start=1)
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not lines:
        raise InputError(argument, f"{p}: is empty")
    header = [h.strip() for h in lines[0][1].split(",")]
    if len(set(header)) != len(header):
        raise InputError(argument, f"{p}: has duplicate column names in its header")
    rows = []
    for i, ln in lines[1:]:
        cells = ln.split(",")
        if len(cells) != len(header):
            raise InputError(
                argument, f"{p}: line {i} has {len(cells)} values, the header has {len(header)}"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise InputError(
                argument, f"{p}: line {i} holds a value that is not a number"
            ) from None
    if not rows:
        raise InputError(argument, f"{p}: has a header but no data rows")
    data = np.array(rows, dtype=float)
    return {name: data[:, j] for j, name in enumerate(header)}
