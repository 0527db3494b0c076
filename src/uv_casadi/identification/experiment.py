"""Experiment records: what was commanded, what was measured, and how noisy each channel is.

An :class:`Experiment` is one recorded run on a uniform time grid: the
commanded thrust (zero-order hold, row k acts over [t_k, t_k+1)), the
measured channels (any of the 12 state names ``x y z phi theta psi u v w p q
r``; NaN where a sample is missing; a channel not measured is absent) and the
noise standard deviation of each measured channel (SI units, radians).

:func:`read_experiment` reads one from the package's own CSV (``t``, the
state columns, ``f1..fn``) or, through a column mapping, from any CSV;
:func:`channel_noise` gives each channel's noise from a sensor suite (the
closed loop's sensors file) or the stated defaults; :func:`record_experiment`
makes a synthetic one from the closed loop's :class:`~uv_casadi.closedloop.Plant`
and :class:`~uv_casadi.closedloop.SensorSuite` (known noise, seeded).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..files import read_csv_table
from ..model.vehicle import EULER_STATE_NAMES

__all__ = [
    "ANGLE_CHANNELS",
    "CHANNELS",
    "DEFAULT_NOISE",
    "Experiment",
    "channel_noise",
    "read_experiment",
    "record_experiment",
]

CHANNELS: tuple[str, ...] = EULER_STATE_NAMES
"""The channels an experiment can hold: the 12-vector [x, y, z, phi, theta, psi, u, v, w, p, q, r]
(SI units, radians)."""

ANGLE_CHANNELS: frozenset[str] = frozenset({"phi", "theta", "psi"})
"""Channels whose residuals are wrapped to (-pi, pi]."""

UNITS: dict[str, str] = dict(
    zip(CHANNELS, ("m",) * 3 + ("rad",) * 3 + ("m/s",) * 3 + ("rad/s",) * 3, strict=True)
)

DEFAULT_NOISE: dict[str, float] = {
    "x": 1.0, "y": 1.0, "z": 0.02,
    "phi": math.radians(0.2), "theta": math.radians(0.2), "psi": math.radians(1.0),
    "u": 0.01, "v": 0.01, "w": 0.01,
    "p": math.radians(0.2), "q": math.radians(0.2), "r": math.radians(0.2),
}  # fmt: skip
"""Noise standard deviation of each channel when no sensors file says otherwise: those of
the closed loop's default suite (:data:`~uv_casadi.closedloop.DEFAULT_SENSORS`): USBL 1 m,
depth 0.02 m, roll and pitch 0.2 deg, heading 1 deg, DVL 0.01 m/s, gyro 0.2 deg/s."""


def _check_channel(argument: str, name: str) -> None:
    if name not in CHANNELS:
        raise InputError(
            argument, f"must name state channels ({', '.join(CHANNELS)}), got {name!r}"
        )


@dataclass(frozen=True, eq=False)
class Experiment:
    """One recorded run.

    Parameters
    ----------
    time : array (N + 1,)
        Sample times (s), uniform (the step may vary by 1e-6 of itself), N >= 1.
    thrust : array (N, n_thrusters) or (N + 1, n_thrusters)
        Commanded thrust (N); row k held over [t_k, t_k+1) (a last row is ignored).
    measurements : mapping of str to array (N + 1,)
        Measured channels by state name (``"u"``, ``"psi"``, ...), SI units and
        radians; NaN where a sample is missing.  At least one finite sample per channel.
    noise : mapping of str to float, optional
        Noise standard deviation of each measured channel (> 0); default
        :data:`DEFAULT_NOISE` for those not given.
    x0 : array (12,), optional
        The initial 12-vector: the guess for the unmeasured channels of the
        first sample (default at rest, level, at the first measured values),
        or the known initial state with ``identify(..., initial_state="known")``.
    current : 3 floats, optional
        The current (NED, m/s) during the run: known, or the first guess when
        it is estimated.  Default: the model's.
    name : str, optional
        For messages and reports (a file name).

    Raises
    ------
    InputError
        On a time that is not finite, not increasing or not uniform, a run
        shorter than one step, a thrust of the wrong shape or not finite, an
        unknown channel, a channel of the wrong length or without a finite
        sample, or a non-positive noise, naming the experiment and the channel.
    """

    time: Any
    thrust: Any
    measurements: Mapping[str, Any]
    noise: Mapping[str, float] = field(default_factory=dict)
    x0: Any = None
    current: Any = None
    name: str = ""

    def __post_init__(self) -> None:
        where = f"experiment {self.name!r}" if self.name else "experiment"
        t = np.array(self.time, dtype=float).reshape(-1)
        if t.size < 2:
            raise InputError(
                f"{where}: time", f"must hold at least two samples (one step), got {t.size}"
            )
        if not np.all(np.isfinite(t)):
            raise InputError(f"{where}: time", "must be finite (a NaN or inf time)")
        steps = np.diff(t)
        if not np.all(steps > 0):
            k = int(np.argmax(steps <= 0))
            raise InputError(
                f"{where}: time",
                f"must be strictly increasing (sample {k + 1}: t = {t[k + 1]:g} after {t[k]:g})",
            )
        dt = float(np.mean(steps))
        if np.max(np.abs(steps - dt)) > 1e-6 * dt:
            raise InputError(
                f"{where}: time",
                f"must be uniformly sampled (steps from {steps.min():g} to {steps.max():g} s); "
                "resample the run onto a uniform grid, NaN where a channel has no sample",
            )
        n = t.size - 1
        f = np.array(self.thrust, dtype=float)
        if f.ndim != 2 or f.shape[0] not in (n, n + 1):
            raise InputError(
                f"{where}: thrust",
                f"must have shape ({n}, n_thrusters) or ({n + 1}, n_thrusters), got {f.shape}",
            )
        f = f[:n]
        if not np.all(np.isfinite(f)):
            raise InputError(f"{where}: thrust", "must be finite (a NaN or inf thrust)")
        meas: dict[str, np.ndarray] = {}
        if not isinstance(self.measurements, Mapping) or not self.measurements:
            raise InputError(f"{where}: measurements", "must map at least one channel to samples")
        for name, values in self.measurements.items():
            _check_channel(f"{where}: measurements", name)
            arr = np.array(values, dtype=float).reshape(-1)
            if arr.size != n + 1:
                raise InputError(
                    f"{where}: channel {name}", f"must have {n + 1} samples, got {arr.size}"
                )
            if not np.any(np.isfinite(arr)):
                raise InputError(f"{where}: channel {name}", "holds no finite sample (all NaN)")
            arr[~np.isfinite(arr)] = np.nan
            meas[name] = arr
        noise: dict[str, float] = {}
        for name, value in dict(self.noise).items():
            _check_channel(f"{where}: noise", name)
            v = float(value)
            if not (math.isfinite(v) and v > 0):
                raise InputError(
                    f"{where}: noise of {name}", f"must be a positive number, got {value!r}"
                )
            noise[name] = v
        for name in meas:
            noise.setdefault(name, DEFAULT_NOISE[name])
        noise = {k: v for k, v in noise.items() if k in meas}
        x0 = None
        if self.x0 is not None:
            x0 = np.array(self.x0, dtype=float).reshape(-1)
            if x0.size != 12 or not np.all(np.isfinite(x0)):
                raise InputError(f"{where}: x0", f"must be 12 finite numbers, got {self.x0!r}")
        current = None
        if self.current is not None:
            current = np.array(self.current, dtype=float).reshape(-1)
            if current.size != 3 or not np.all(np.isfinite(current)):
                raise InputError(
                    f"{where}: current",
                    f"must be 3 finite numbers (NED, m/s), got {self.current!r}",
                )
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "thrust", f)
        object.__setattr__(self, "measurements", meas)
        object.__setattr__(self, "noise", noise)
        object.__setattr__(self, "x0", x0)
        object.__setattr__(self, "current", current)

    @property
    def dt(self) -> float:
        """The sample interval (s)."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def n_samples(self) -> int:
        """N + 1."""
        return int(self.time.size)

    @property
    def n_thrusters(self) -> int:
        """Columns of the thrust."""
        return int(self.thrust.shape[1])

    @property
    def channels(self) -> tuple[str, ...]:
        """The measured channels, in state order."""
        return tuple(c for c in CHANNELS if c in self.measurements)

    def replace(self, **changes: Any) -> Experiment:
        """A copy with some fields changed (validated again)."""
        values = {
            "time": self.time, "thrust": self.thrust, "measurements": self.measurements,
            "noise": self.noise, "x0": self.x0, "current": self.current, "name": self.name,
        }  # fmt: skip
        values.update(changes)
        return Experiment(**values)


def channel_noise(sensors: Any = None) -> dict[str, float]:
    """The noise standard deviation of each channel from a sensor suite.

    Parameters
    ----------
    sensors : SensorSuite, path-like or None
        A :class:`~uv_casadi.closedloop.SensorSuite` or a sensors file (TOML, the
        closed loop's format).  ``None``: :data:`DEFAULT_NOISE`.  A channel
        measured by several sensors gets the smallest noise; the ``state``
        kind gives every channel.  A sensor of zero noise is taken at 1e-9.

    Returns
    -------
    dict of str to float
        By channel name; only the channels the suite measures (all for ``None``).
    """
    if sensors is None:
        return dict(DEFAULT_NOISE)
    from ..closedloop import SensorSuite, load_sensors

    suite = sensors if isinstance(sensors, SensorSuite) else load_sensors(sensors)
    out: dict[str, float] = {}
    for name in suite.names:
        sensor = suite[name]
        for output, std in zip(sensor.outputs, sensor.std, strict=True):
            value = max(float(std), 1e-9)
            out[output] = min(out.get(output, math.inf), value)
    return out


def read_experiment(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str] | None = None,
    noise: Mapping[str, float] | None = None,
    n_thrusters: int | None = None,
    x0: Any = None,
    current: Any = None,
    argument: str = "path",
) -> Experiment:
    """Read a recorded run from a CSV.

    Parameters
    ----------
    path : path-like
        A CSV with a header row.  The package's own (``uv-casadi simulate``):
        ``t``, state columns ``x .. r`` (any subset: a missing column is a
        channel not measured), ``f1 .. fn``; NaN (or an empty cell) for a
        missing sample.
    columns : mapping of str to str, optional
        The file's column of each of the package's names: ``{"t": "time",
        "z": "depth", "f1": "thr_port"}``; names not mapped keep their own.
    noise : mapping of str to float, optional
        Noise per channel; default :data:`DEFAULT_NOISE`.
    n_thrusters : int, optional
        Thrust columns expected (default: ``f1, f2, ...`` up to the first missing).
    x0, current : optional
        See :class:`Experiment`.
    argument : str, optional
        The argument that named the file, for messages.

    Raises
    ------
    InputError
        Naming the file and the column: a missing ``t`` or thrust column, a
        mapping to a column the file lacks, a time that is not increasing, a
        run shorter than one step, an all-NaN channel.
    """
    p = Path(path)
    mapping = dict(columns or {})
    for ours in mapping:
        if ours not in ("t", *CHANNELS) and not (ours.startswith("f") and ours[1:].isdigit()):
            raise InputError(
                "columns",
                f"maps {ours!r}, which is none of t, {', '.join(CHANNELS)}, f1, f2, ...",
            )
    table = _read_with_blanks(p, argument)
    for ours, theirs in mapping.items():
        if theirs not in table:
            raise InputError(
                argument,
                f"{p}: has no column {theirs!r} (mapped to {ours}); its columns are "
                f"{', '.join(table)}",
            )

    def col(name: str) -> np.ndarray | None:
        return table.get(mapping.get(name, name))

    t = col("t")
    if t is None:
        raise InputError(argument, f"{p}: has no time column {mapping.get('t', 't')!r}")
    if n_thrusters is None:
        n_thr = 0
        while col(f"f{n_thr + 1}") is not None:
            n_thr += 1
    else:
        n_thr = int(n_thrusters)
    thrust_cols = []
    for i in range(max(n_thr, 1)):
        c = col(f"f{i + 1}")
        if c is None:
            raise InputError(
                argument, f"{p}: has no thrust column {mapping.get(f'f{i + 1}', f'f{i + 1}')!r}"
            )
        if not np.all(np.isfinite(c[:-1])):
            raise InputError(
                argument, f"{p}: column {mapping.get(f'f{i + 1}', f'f{i + 1}')} holds a NaN thrust"
            )
        thrust_cols.append(c)
    meas: dict[str, np.ndarray] = {}
    for name in CHANNELS:
        c = col(name)
        if c is None:
            continue
        if not np.any(np.isfinite(c)):
            raise InputError(argument, f"{p}: column {mapping.get(name, name)} is all NaN")
        meas[name] = c
    if not meas:
        raise InputError(
            argument, f"{p}: holds no measured channel (none of {', '.join(CHANNELS)})"
        )
    try:
        return Experiment(
            time=t, thrust=np.column_stack(thrust_cols), measurements=meas,
            noise=dict(noise or {}), x0=x0, current=current, name=p.name,
        )  # fmt: skip
    except InputError as exc:
        raise InputError(argument, f"{p}: {exc.detail} ({exc.argument})") from None


def _read_with_blanks(path: Path, argument: str) -> dict[str, np.ndarray]:
    """:func:`~uv_casadi.files.read_csv_table`, with empty cells and ``nan`` read as NaN."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return read_csv_table(path, argument=argument)  # its own message
    if (
        ",," not in text
        and ",\n" not in text
        and not any(ln.startswith(",") for ln in text.splitlines())
    ):
        return read_csv_table(path, argument=argument)
    import tempfile

    lines = []
    for ln in text.splitlines():
        if ln.strip() and not ln.lstrip().startswith("#"):
            cells = [c if c.strip() else "nan" for c in ln.split(",")]
            ln = ",".join(cells)
        lines.append(ln)
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / path.name
        copy.write_text("\n".join(lines) + "\n", encoding="utf-8")
        try:
            return read_csv_table(copy, argument=argument)
        except InputError as exc:
            raise InputError(argument, exc.detail.replace(str(copy), str(path))) from None


def record_experiment(
    plant: Any,
    thrust: Any,
    t_final: float,
    *,
    sensors: Any = None,
    sample_rate: float = 10.0,
    x0: Any = None,
    seed: Any = None,
    name: str = "",
) -> tuple[Experiment, np.ndarray]:
    """A synthetic run: the closed loop's plant under a thrust history, seen by its sensors.

    Parameters
    ----------
    plant : uv_casadi.closedloop.Plant
        The "real" vehicle (its own numbers, current, disturbance).
    thrust : array (n_thrusters,), array (N, n_thrusters) or callable
        Commanded thrust (N): constant, one row per sample interval, or a law
        ``thrust(t, state)`` of the time and the true 12-vector, evaluated at each
        sample and held over the interval (an autopilot: the hull is unstable in
        open loop).  The experiment records what was commanded.
    t_final : float
        Duration (s), a whole number of sample intervals.
    sensors : SensorSuite, optional
        Default :meth:`~uv_casadi.closedloop.SensorSuite.default`.  Each sensor's
        samples fall on the experiment's grid (a sensor faster than
        ``sample_rate`` is decimated); drop-outs are NaN.  Lever arms must be zero
        (a channel is a state).
    sample_rate : float, optional
        The experiment's grid (Hz); a whole number of plant steps.  Default 10.
    x0 : array (12,), optional
        True initial state; default at rest.
    seed : optional
        Seeds the plant (current walk, disturbance) and the sensors' draws.

    Returns
    -------
    (Experiment, numpy.ndarray)
        The run (noise per channel from the suite) and the true 12-vectors on its
        grid, shape (N + 1, 12).
    """
    from ..closedloop import SensorSuite

    suite = SensorSuite.default() if sensors is None else sensors
    for sname in suite.names:
        if any(v != 0.0 for v in suite[sname].lever_arm):
            raise InputError(
                "sensors", f"sensor {sname!r} has a lever arm; identification takes state channels"
            )
    dt_sample = 1.0 / float(sample_rate)
    n = round(float(t_final) / dt_sample)
    if n < 1 or abs(n * dt_sample - float(t_final)) > 1e-9 * max(1.0, float(t_final)):
        raise InputError(
            "t_final", f"must be a whole number of 1/{sample_rate:g} s, got {t_final!r}"
        )
    root = np.random.SeedSequence(seed)
    seed_plant, seed_sensors = root.spawn(2)
    plant.reset(x0=x0, seed=seed_plant)
    per = round(dt_sample / plant.dt_)
    if abs(per * plant.dt_ - dt_sample) > 1e-9:
        raise InputError("sample_rate", f"must be a whole number of plant steps ({plant.dt_:g} s)")
    law = thrust if callable(thrust) else None
    n_thr = plant.model_.n_thrusters
    if law is None:
        f = np.array(thrust, dtype=float)
        f = np.tile(f.reshape(1, -1), (n, 1)) if f.ndim == 1 else f[:n]
        if f.shape != (n, n_thr):
            raise InputError(
                "thrust", f"must have {n} rows of {n_thr} (one per sample interval), got {f.shape}"
            )
    else:
        f = np.empty((n, n_thr))
    truth = np.empty((n + 1, 12))
    truth[0] = plant.truth
    fine = [truth[0:1]]
    for k in range(n):
        if law is not None:
            f[k] = np.asarray(law(k * dt_sample, truth[k]), dtype=float).reshape(-1)
        seg = plant.advance(f[k], per)
        truth[k + 1] = seg.euler_states[-1]
        fine.append(seg.euler_states[1:])
    states = np.concatenate(fine)
    schedule = suite.schedule(n * per, plant.dt_, seed_sensors)
    meas = {c: np.full(n + 1, np.nan) for c in CHANNELS}
    seen: set[str] = set()
    for m in schedule.measurements(0, n * per, states):
        pos = m.time / dt_sample
        kk = round(pos)
        if abs(pos - kk) > 1e-6:
            continue  # between the experiment's samples
        for out, value in zip(suite[m.sensor].outputs, m.value, strict=True):
            meas[out][kk] = value
            seen.add(out)
    noise = channel_noise(suite)
    exp = Experiment(
        time=np.arange(n + 1) * dt_sample, thrust=f,
        measurements={c: meas[c] for c in CHANNELS if c in seen},
        noise={c: noise[c] for c in seen}, x0=truth[0], name=name,
    )  # fmt: skip
    return exp, truth
