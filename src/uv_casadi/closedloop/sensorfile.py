"""Sensor files (TOML): a ``[sensors]`` section with one table per instrument.

:func:`sensors_to_toml` writes a suite (by default the defaults, to read and
change); :func:`load_sensors` and :func:`sensors_from_toml` read one back.
SI units and radians, as every file of the package::

    [sensors.dvl]
    kind = "dvl"                  # depth, position, ahrs, gyro, dvl, state
    rate = 5.0                    # Hz
    noise = [0.01, 0.01, 0.01]    # standard deviation of u, v, w (m/s)
    dropout = 0.05                # probability that a sample is lost
    lever_arm = [0.0, 0.0, 0.0]   # m, body frame, from the CG

``kind`` may be left out when the table is named after its kind; ``dropout``
and ``lever_arm`` default to 0.  An unknown table or key, a wrong type or a
non-physical value is an :class:`~uv_casadi.errors.InputError` that names
the key (``[sensors.dvl].rate``) and the file.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..validation import check_instance
from .sensors import SENSOR_KINDS, Sensor, SensorSuite

__all__ = [
    "load_sensors",
    "resolve_sensors",
    "sensors_from_dict",
    "sensors_from_toml",
    "sensors_to_toml",
]

_KEYS = ("kind", "rate", "noise", "dropout", "lever_arm")
_FIELD_ARGUMENT = {f"Sensor.{k}": k for k in _KEYS}


def _number(value: float) -> str:
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(float(value))


def sensors_to_toml(suite: SensorSuite | None = None) -> str:
    """The TOML ``[sensors]`` section of a suite (default :meth:`SensorSuite.default`)."""
    suite = SensorSuite.default() if suite is None else suite
    lines = [
        "# Sensors of the closed loop (uv_casadi): SI units and radians.",
        "# rate: samples per second (Hz); noise: standard deviation of each output;",
        "# dropout: probability that a sample is lost; lever_arm: mounting point,",
        "# body frame (m, from the CG), for depth, position and dvl.",
        "",
    ]
    for name in suite.names:
        sensor = suite[name]
        spec = SENSOR_KINDS[sensor.kind]
        outs = ", ".join(f"{o} ({u})" for o, u in zip(spec.outputs, spec.units, strict=True))
        std = sensor.std.tolist()
        noise = ", ".join(_number(v) for v in std)
        degrees = ""
        if any(u.startswith("rad") for u in spec.units):
            degrees = "  (" + ", ".join(
                f"{math.degrees(v):.3g}" + (" deg/s" if u == "rad/s" else " deg")
                if u.startswith("rad") else _number(v)
                for v, u in zip(std, spec.units, strict=True)
            ) + ")"  # fmt: skip
        lines += [
            f"[sensors.{name}]",
            f'kind = "{sensor.kind}"  # {spec.description}: {outs}',
            f"rate = {_number(sensor.rate)}  # Hz",
            f"noise = [{noise}]  # standard deviations{degrees}",
            f"dropout = {_number(sensor.dropout)}  # probability that a sample is lost",
        ]
        if spec.lever_arm:
            arm = ", ".join(_number(v) for v in sensor.lever_arm)
            lines.append(f"lever_arm = [{arm}]  # m, body frame, from the CG")
        lines.append("")
    return "\n".join(lines)


def sensors_from_dict(data: Mapping[str, Any], source: str | None = None) -> SensorSuite:
    """A suite from the parsed ``[sensors]`` table: ``{name: {kind, rate, noise, ...}}``."""
    if not isinstance(data, Mapping) or not data:
        raise InputError("[sensors]", "must hold at least one sensor table", source=source)
    items: dict[str, Sensor] = {}
    for name, table in data.items():
        where = f"[sensors.{name}]"
        if not isinstance(table, Mapping):
            raise InputError(where, f"must be a table, got {table!r}", source=source)
        unknown = [k for k in table if k not in _KEYS]
        if unknown:
            raise InputError(
                f"{where}.{unknown[0]}",
                f"is an unknown key; a sensor takes {', '.join(_KEYS)}",
                source=source,
            )
        kwargs = dict(table)
        if "kind" not in kwargs:
            if name not in SENSOR_KINDS:
                raise InputError(
                    f"{where}.kind",
                    f"is missing (and {name!r} is not a kind: {', '.join(SENSOR_KINDS)})",
                    source=source,
                )
            kwargs["kind"] = name
        for key in ("rate", "noise"):
            if key not in kwargs:
                raise InputError(f"{where}.{key}", "is missing", source=source)
        for key in ("noise", "lever_arm"):
            if isinstance(kwargs.get(key), list):
                kwargs[key] = tuple(kwargs[key])
        try:
            items[name] = Sensor(**kwargs)
        except InputError as exc:
            key = _FIELD_ARGUMENT.get(exc.argument, exc.argument)
            raise InputError(f"{where}.{key}", exc.detail, source=source) from None
    return SensorSuite(items)


def sensors_from_toml(text: str, source: str | None = None) -> SensorSuite:
    """A suite from the text of a sensor file (its ``[sensors]`` section; nothing else).

    Raises
    ------
    InputError
        On a TOML syntax error, a top-level table other than ``[sensors]``,
        an unknown key, a missing rate or noise, or a non-physical value,
        naming the key.
    """
    where = source or "sensor file"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("text", f"is not valid TOML ({exc})", source=where) from None
    other = [k for k in data if k != "sensors"]
    if other:
        raise InputError(
            f"[{other[0]}]", "is an unknown table; a sensor file holds [sensors]", source=where
        )
    if "sensors" not in data:
        raise InputError("[sensors]", "is missing", source=where)
    return sensors_from_dict(data["sensors"], source=where)


def load_sensors(path: str | os.PathLike[str]) -> SensorSuite:
    """Read a sensor file (as :func:`sensors_to_toml` writes)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError("path", f"{p}: cannot read it ({exc.strerror or exc})") from None
    return sensors_from_toml(text, str(p))


def resolve_sensors(sensors: SensorSuite | str | os.PathLike[str] | None) -> SensorSuite:
    """A suite from ``"default"``, ``"perfect"``, a TOML file's path, or a suite.

    ``None`` is the default suite.  (The ``--sensors`` values of the command line.)
    """
    if sensors is None or (isinstance(sensors, str) and sensors == "default"):
        return SensorSuite.default()
    if isinstance(sensors, str) and sensors == "perfect":
        return SensorSuite.perfect()
    if isinstance(sensors, (str, os.PathLike)):
        return load_sensors(sensors)
    check_instance("sensors", sensors, SensorSuite, '"default", "perfect" or a TOML file')
    return sensors
