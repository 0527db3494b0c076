"""Validation at the public boundary, in one place.

Each function checks one kind of value, converts it (to a float, an array,
an int) and raises :class:`~uv_casadi.errors.InputError` naming the Python
argument, what was expected and what came.  Public functions call these
before doing any work; nothing further in is validated again.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from typing import Any

import numpy as np

from .errors import InputError

__all__ = [
    "ANGLE_LIMIT",
    "available_memory",
    "check_choice",
    "check_instance",
    "check_integer",
    "check_memory",
    "check_number",
    "check_pose_or_state",
    "check_state",
    "check_vector",
]


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def check_number(
    name: str,
    value: Any,
    *,
    unit: str = "",
    positive: bool = False,
    non_negative: bool = False,
    finite: bool = True,
) -> float:
    """A real number (not a bool), finite unless ``finite=False``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : Any
    unit : str, optional
        Its unit, for the message (``"s"``, ``"N"``).
    positive, non_negative : bool, optional
        Require ``value > 0`` or ``value >= 0``.
    finite : bool, optional
        Require a finite value (default); ``False`` admits +-inf, never NaN.

    Returns
    -------
    float
    """
    sign = "positive " if positive else "non-negative " if non_negative else ""
    fin = "finite " if finite else ""
    expected = f"must be a {sign}{fin}number{_unit(unit)}"
    if isinstance(value, (bool, np.bool_, str, bytes, complex, np.complexfloating)):
        raise InputError(name, f"{expected}, got {value!r}")
    if isinstance(value, np.floating) and value.dtype.itemsize < 8:
        value = float(str(value))  # np.float32(0.01) means 0.01, not 0.009999999776
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(name, f"{expected}, got {value!r}") from None
    if math.isnan(v) or (finite and not math.isfinite(v)):
        raise InputError(name, f"{expected}, got {value!r}")
    if (positive and not v > 0) or (non_negative and not v >= 0):
        raise InputError(name, f"{expected}, got {value!r}")
    return v


def check_integer(
    name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """An integer (not a bool, not a float), within ``[minimum, maximum]`` where given."""
    bounds = ""
    if minimum is not None and maximum is not None:
        bounds = f" from {minimum} to {maximum}"
    elif minimum is not None:
        bounds = f" of at least {minimum}"
    elif maximum is not None:
        bounds = f" of at most {maximum}"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(name, f"must be an integer{bounds}, got {value!r}")
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        raise InputError(name, f"must be an integer{bounds}, got {v}")
    return v


def check_vector(
    name: str,
    value: Any,
    size: int | Iterable[int],
    *,
    unit: str = "",
    what: str = "",
    finite: bool = True,
    non_negative: bool = False,
    broadcast: bool = False,
) -> np.ndarray:
    """A flat float array of one of the given sizes.

    Parameters
    ----------
    name : str
    value : Any
        Anything ``numpy.asarray`` turns into numbers.
    size : int or iterable of int
        The admitted lengths.
    unit, what : str, optional
        Unit and a description of the entries (``"[x, y, z]"``), for the message.
    finite : bool, optional
        Refuse NaN and +-inf (default); ``False`` refuses NaN only.
    non_negative : bool, optional
        Refuse negative entries.
    broadcast : bool, optional
        A single number is repeated to the (single) size.

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    sizes = (size,) if isinstance(size, int) else tuple(size)
    count = " or ".join(str(s) for s in sizes)
    kind = "non-negative " if non_negative else ""
    fin = "finite " if finite else ""
    desc = f" {what}" if what else ""
    expected = f"must be {count} {kind}{fin}numbers{desc}{_unit(unit)}"
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise InputError(name, f"{expected}, got {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise InputError(name, f"{expected}, got {value!r}") from None
    if raw.dtype.kind not in "iuf":  # booleans, complex numbers, strings, objects
        try:  # an object array of plain numbers (a list mixing ints and floats) is fine
            ok = raw.dtype.kind == "O" and all(
                isinstance(v, (int, float, np.integer, np.floating))
                and not isinstance(v, (bool, np.bool_))
                for v in raw.reshape(-1)
            )
        except TypeError:
            ok = False
        if not ok:
            raise InputError(name, f"{expected}, got {value!r}")
    try:
        arr = np.array(raw, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(name, f"{expected}, got {value!r}") from None
    if broadcast and arr.size == 1 and len(sizes) == 1:
        arr = np.repeat(arr, sizes[0])
    if arr.size not in sizes:
        raise InputError(name, f"{expected}, got {arr.size} values")
    if np.any(np.isnan(arr)) or (finite and not np.all(np.isfinite(arr))):
        raise InputError(name, f"{expected}, got a NaN or infinite value in {value!r}")
    if non_negative and np.any(arr < 0):
        raise InputError(name, f"{expected}, got {value!r}")
    return arr


EULER_STATE_DESCRIPTION = "[x, y, z, phi, theta, psi, u, v, w, p, q, r]"
POSE_DESCRIPTION = "[x, y, z, phi, theta, psi]"


ANGLE_LIMIT = 1e4
"""|phi|, |theta|, |psi| at most this (rad) in a state given as input: sines and
cosines of larger angles carry no precision worth the name (1e300 rad is a typo)."""


def _check_angles(name: str, arr: np.ndarray) -> np.ndarray:
    angles = arr[3:6]
    if np.any(np.abs(angles) > ANGLE_LIMIT):
        raise InputError(
            name,
            f"must have roll, pitch and yaw within +-{ANGLE_LIMIT:g} rad, got {angles.tolist()}",
        )
    return arr


def check_state(name: str, value: Any) -> np.ndarray:
    """A 12-vector [eta; nu] (m, rad, m/s, rad/s); ``None`` is rest at the origin."""
    if value is None:
        return np.zeros(12)
    arr = check_vector(name, value, 12, what=EULER_STATE_DESCRIPTION, unit="m, rad, m/s, rad/s")
    return _check_angles(name, arr)


def check_pose_or_state(name: str, value: Any) -> np.ndarray:
    """A pose at rest (6 values) or a full state (12), as the 12-vector [eta; nu]."""
    if value is None:
        return np.zeros(12)
    arr = check_vector(
        name, value, (6, 12), what=f"{POSE_DESCRIPTION} or {EULER_STATE_DESCRIPTION}",
        unit="m, rad, m/s, rad/s",
    )  # fmt: skip
    _check_angles(name, arr)
    return np.concatenate([arr, np.zeros(6)]) if arr.size == 6 else arr


def available_memory() -> int | None:
    """Bytes of memory this machine has available now (``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (OSError, ValueError, AttributeError):
        return None


MEMORY_SHARE = 0.5
"""A run may take at most this share of the memory available when it starts."""


def check_memory(name: str, nbytes: float, what: str) -> None:
    """Refuse, before any work, a request whose arrays would not fit in memory.

    Parameters
    ----------
    name : str
        The argument that sets the size (``"t_final"``, ``"intervals"``).
    nbytes : float
        The estimated bytes of the request's arrays.
    what : str
        The request in words, e.g. ``"2e+11 steps of 13 states"``.
    """
    avail = available_memory()
    if avail is not None and nbytes > MEMORY_SHARE * avail:
        raise InputError(
            name,
            f"asks for {what}, about {_size(nbytes)} of arrays, more than half the "
            f"{_size(avail)} this machine has available: make it smaller",
        )


def _size(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if nbytes < 1024 or unit == "PiB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024
    return f"{nbytes:.3g} PiB"  # pragma: no cover


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """One of the named choices."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        raise InputError(name, f"must be one of {', '.join(options)}, got {value!r}")
    return value


def check_instance(name: str, value: Any, cls: type | tuple[type, ...], hint: str = "") -> None:
    """``isinstance(value, cls)``, or an error saying what to pass (``hint``)."""
    if not isinstance(value, cls):
        names = cls.__name__ if isinstance(cls, type) else " or ".join(c.__name__ for c in cls)
        extra = f" ({hint})" if hint else ""
        raise InputError(name, f"must be a {names}{extra}, got {type(value).__name__}")
