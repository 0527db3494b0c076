"""The sensors of a real AUV: each with its rate, noise, drop-outs and mounting point.

A :class:`Sensor` is one instrument of a kind in :data:`SENSOR_KINDS`; a
:class:`SensorSuite` names the instruments on board.  Every kind measures a
function ``h`` of the 12-vector ``[x, y, z, phi, theta, psi, u, v, w, p, q,
r]`` (NED, body x forward, z down; nu is the velocity over ground)::

    depth     z + [R r_s]_z                       pressure sensor (m)
    position  [x, y] + [R r_s]_xy                 position fix: USBL, or GNSS at the surface (m)
    ahrs      [phi, theta, psi]                   attitude and heading reference (rad)
    gyro      [p, q, r]                           angular rates (rad/s)
    dvl       [u, v, w] + omega x r_s             velocity over ground at the DVL, body axes (m/s)
    state     the 12-vector itself                "perfect": the true state, no noise

with ``R`` the body-to-NED rotation (docs/theory.md, correction 1) and ``r_s`` the
sensor's lever arm (body frame, m, from the centre of gravity).  A sample is
``h(x) + e`` with ``e`` Gaussian of the sensor's standard deviations, angles
wrapped to (-pi, pi]; it is missing with the sensor's drop-out probability.
``h`` is a named CasADi Function, and its Jacobian (:class:`MeasurementModel`)
is the one the estimator uses: the instrument and the filter share the
physics of the instrument, not its noise draws.

Defaults (:meth:`SensorSuite.default`) are those of a small AUV's navigation
suite; :func:`uv_casadi.closedloop.sensorfile.sensors_to_toml` writes them as
a TOML ``[sensors]`` section to read and change.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..errors import InputError
from ..model.kinematics import rotation_from_euler
from ..model.vehicle import EULER_STATE_NAMES
from ..validation import check_choice, check_number, check_vector

__all__ = [
    "DEFAULT_SENSORS",
    "SENSOR_KINDS",
    "Measurement",
    "MeasurementModel",
    "Sensor",
    "SensorKind",
    "SensorSchedule",
    "SensorSuite",
    "measurement_model",
]


@dataclass(frozen=True)
class SensorKind:
    """What one kind of sensor measures.

    Attributes
    ----------
    outputs : tuple of str
        Names of the measured quantities.
    units : tuple of str
        Their SI units.
    angles : tuple of bool
        Which outputs are angles (their residuals are wrapped to (-pi, pi]).
    lever_arm : bool
        Whether the mounting point matters (it does not for angles and rates).
    description : str
    """

    outputs: tuple[str, ...]
    units: tuple[str, ...]
    angles: tuple[bool, ...]
    lever_arm: bool
    description: str


SENSOR_KINDS: dict[str, SensorKind] = {
    "depth": SensorKind(("z",), ("m",), (False,), True, "pressure depth"),
    "position": SensorKind(
        ("x", "y"), ("m", "m"), (False, False), True, "position fix (USBL, GNSS at the surface)"
    ),
    "ahrs": SensorKind(
        ("phi", "theta", "psi"),
        ("rad",) * 3,
        (True,) * 3,
        False,
        "attitude and heading reference",
    ),
    "gyro": SensorKind(("p", "q", "r"), ("rad/s",) * 3, (False,) * 3, False, "angular rates"),
    "dvl": SensorKind(
        ("u", "v", "w"),
        ("m/s",) * 3,
        (False,) * 3,
        True,
        "Doppler velocity log: velocity over ground, body axes",
    ),
    "state": SensorKind(
        EULER_STATE_NAMES,
        ("m",) * 3 + ("rad",) * 3 + ("m/s",) * 3 + ("rad/s",) * 3,
        (False,) * 3 + (True,) * 3 + (False,) * 6,
        False,
        "the true state (perfect sensing)",
    ),
}
"""The sensor kinds, by name (see the module docstring for each ``h``)."""

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class Sensor:
    """One instrument: its kind, sample rate, noise, drop-outs and mounting point.

    Parameters
    ----------
    kind : str
        One of :data:`SENSOR_KINDS`.
    rate : float
        Samples per second (Hz), > 0.  Samples fall on the plant's time grid
        nearest to ``k / rate``.
    noise : float or sequence of float
        Standard deviation of each output, in its SI unit (m, rad, m/s,
        rad/s); a single number applies to every output.  0 is a perfect
        output (the estimator then trusts it to
        :data:`~uv_casadi.closedloop.estimator.NOISE_FLOOR`).
    dropout : float, optional
        Probability in [0, 1) that a sample is missing.  Default 0.
    lever_arm : 3 floats, optional
        Mounting point in the body frame (m, from the centre of gravity), for
        ``depth``, ``position`` and ``dvl``.  Default the origin.

    Raises
    ------
    InputError
        On an unknown kind, a non-positive rate, a negative noise, a drop-out
        outside [0, 1), or a lever arm on a kind that has none, naming the field.
    """

    kind: str
    rate: float
    noise: float | tuple[float, ...]
    dropout: float = 0.0
    lever_arm: Vector3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check_choice("Sensor.kind", self.kind, SENSOR_KINDS)
        spec = SENSOR_KINDS[self.kind]
        rate = check_number("Sensor.rate", self.rate, unit="Hz", positive=True)
        noise = check_vector(
            "Sensor.noise", self.noise, len(spec.outputs), unit="/".join(dict.fromkeys(spec.units)),
            what=f"[{', '.join(spec.outputs)}]", non_negative=True, broadcast=True,
        )  # fmt: skip
        dropout = check_number("Sensor.dropout", self.dropout, non_negative=True)
        if dropout >= 1.0:
            raise InputError("Sensor.dropout", f"must be a probability below 1, got {dropout!r}")
        arm = check_vector("Sensor.lever_arm", self.lever_arm, 3, unit="m", what="[x, y, z]")
        if not spec.lever_arm and np.any(arm != 0):
            raise InputError(
                "Sensor.lever_arm", f"must be zero for a {self.kind} sensor, got {arm.tolist()}"
            )
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "noise", tuple(float(v) for v in noise))
        object.__setattr__(self, "dropout", dropout)
        object.__setattr__(self, "lever_arm", (float(arm[0]), float(arm[1]), float(arm[2])))

    @property
    def outputs(self) -> tuple[str, ...]:
        """The names of the measured quantities."""
        return SENSOR_KINDS[self.kind].outputs

    @property
    def std(self) -> np.ndarray:
        """The noise standard deviations as an array, shape (n_outputs,)."""
        return np.array(self.noise, dtype=float)

    @property
    def period(self) -> float:
        """1 / rate (s)."""
        return 1.0 / float(self.rate)

    def replace(self, **changes: Any) -> Sensor:
        """A copy with some fields changed (validated again)."""
        values: dict[str, Any] = {
            "kind": self.kind, "rate": self.rate, "noise": self.noise,
            "dropout": self.dropout, "lever_arm": self.lever_arm,
        }  # fmt: skip
        unknown = set(changes) - set(values)
        if unknown:
            raise InputError("changes", f"must name fields of Sensor, got {sorted(unknown)}")
        values.update(changes)
        return Sensor(**values)

    def model(self) -> MeasurementModel:
        """Its :class:`MeasurementModel` (``h`` and its exact Jacobian)."""
        return measurement_model(self.kind, self.lever_arm)


DEFAULT_SENSORS: dict[str, Sensor] = {
    "depth": Sensor("depth", rate=10.0, noise=0.02),
    "ahrs": Sensor(
        "ahrs", rate=10.0, noise=(math.radians(0.2), math.radians(0.2), math.radians(1.0))
    ),
    "gyro": Sensor("gyro", rate=20.0, noise=math.radians(0.2)),
    "dvl": Sensor("dvl", rate=5.0, noise=0.01, dropout=0.05),
    "position": Sensor("position", rate=1.0, noise=1.0, dropout=0.1),
}
"""The default suite (:meth:`SensorSuite.default`): a small AUV's navigation sensors.

* ``depth``: a pressure sensor, 10 Hz, 0.02 m;
* ``ahrs``: 10 Hz, roll and pitch 0.2 deg, heading 1 deg (magnetic);
* ``gyro``: 20 Hz, 0.2 deg/s;
* ``dvl``: bottom lock, 5 Hz, 0.01 m/s, 5 % of the pings lost;
* ``position``: a USBL fix, 1 Hz, 1 m, 10 % of the fixes lost.
"""


@dataclass(frozen=True)
class SensorSuite:
    """The sensors on board, by name.

    Parameters
    ----------
    sensors : mapping of str to Sensor
        Names are free (``"dvl"``, ``"dvl_aft"``); each value is a
        :class:`Sensor`.  At least one.

    Build the usual ones with :meth:`default` and :meth:`perfect`, or read
    a TOML file (:func:`~uv_casadi.closedloop.sensorfile.load_sensors`).
    """

    sensors: Mapping[str, Sensor] = field(default_factory=lambda: dict(DEFAULT_SENSORS))

    def __post_init__(self) -> None:
        if not isinstance(self.sensors, Mapping) or not self.sensors:
            raise InputError(
                "SensorSuite.sensors",
                f"must be a non-empty mapping of names to Sensor, got {self.sensors!r}",
            )
        items: dict[str, Sensor] = {}
        for name, sensor in self.sensors.items():
            if not isinstance(name, str) or not name:
                raise InputError("SensorSuite.sensors", f"must have names (str), got {name!r}")
            if not isinstance(sensor, Sensor):
                raise InputError(
                    f"SensorSuite.sensors[{name!r}]",
                    f"must be a Sensor, got {type(sensor).__name__}",
                )
            items[name] = sensor
        object.__setattr__(self, "sensors", _FrozenMapping(items))

    @classmethod
    def default(cls) -> SensorSuite:
        """The default suite, :data:`DEFAULT_SENSORS`."""
        return cls(dict(DEFAULT_SENSORS))

    @classmethod
    def perfect(cls, rate: float = 10.0) -> SensorSuite:
        """One ``state`` sensor: the true 12-vector, without noise, at ``rate`` (Hz)."""
        return cls({"truth": Sensor("state", rate=rate, noise=0.0)})

    def __getitem__(self, name: str) -> Sensor:
        try:
            return self.sensors[name]
        except KeyError:
            raise InputError(
                "name", f"must be a sensor of the suite ({', '.join(self.sensors)}), got {name!r}"
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self.sensors)

    def __len__(self) -> int:
        return len(self.sensors)

    @property
    def names(self) -> tuple[str, ...]:
        """The sensors' names, in order."""
        return tuple(self.sensors)

    def replace(self, name: str, **changes: Any) -> SensorSuite:
        """A suite with one sensor changed (``suite.replace("dvl", rate=2.0)``)."""
        items = dict(self.sensors)
        items[name] = self[name].replace(**changes)
        return SensorSuite(items)

    def with_sensor(self, name: str, sensor: Sensor | None) -> SensorSuite:
        """A suite with a sensor added or replaced, or removed (``None``)."""
        items = dict(self.sensors)
        if sensor is None:
            self[name]  # its own error when unknown
            del items[name]
        else:
            items[name] = sensor
        return SensorSuite(items)

    def schedule(self, n_steps: int, dt: float, seed: Any = None) -> SensorSchedule:
        """Draw the samples of a run of ``n_steps`` plant steps of ``dt`` (s).

        Each sensor draws its noise and drop-outs from its own stream of
        ``numpy.random.SeedSequence(seed)`` (spawned by position in the
        suite), so a run is reproducible from the seed, and changing one
        sensor does not change another's draws.
        """
        return SensorSchedule(self, n_steps, dt, seed)


class _FrozenMapping(Mapping[str, Sensor]):
    """A read-only mapping (the suite is frozen: nothing changes it in place)."""

    def __init__(self, items: dict[str, Sensor]) -> None:
        self._items = items

    def __getitem__(self, key: str) -> Sensor:
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(tuple(self._items.items()))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mapping) and dict(self._items) == dict(other)

    def __repr__(self) -> str:
        return repr(self._items)


@dataclass(frozen=True)
class Measurement:
    """One sample of one sensor.

    Attributes
    ----------
    sensor : str
        The sensor's name in the suite.
    time : float
        Sample time (s).
    value : numpy.ndarray
        The measured outputs, shape (n_outputs,), SI units, angles in (-pi, pi].
    """

    sensor: str
    time: float
    value: np.ndarray


class MeasurementModel:
    """``h(state) -> y`` of a sensor kind and lever arm, with its exact Jacobian.

    Attributes
    ----------
    function : casadi.Function
        ``{kind}_measurement(state) -> (y, H)``: the outputs and ``dy/dstate``
        (n_outputs, 12), by :func:`casadi.jacobian`.
    linear : bool
        ``H`` does not depend on the state (then ``h(x) = H x + h(0)``,
        evaluated in numpy).
    jacobian : numpy.ndarray or None
        The constant ``H`` when linear.
    angles : numpy.ndarray of bool
        Which outputs are angles.
    any_angle : bool
        Whether any is.
    """

    def __init__(self, kind: str, lever_arm: Vector3) -> None:
        x = ca.SX.sym("state", 12)
        rot = rotation_from_euler(x[3], x[4], x[5])
        arm = ca.DM(lever_arm)
        if kind == "depth":
            y = x[2] + (rot @ arm)[2]
        elif kind == "position":
            y = x[0:2] + (rot @ arm)[0:2]
        elif kind == "ahrs":
            y = x[3:6]
        elif kind == "gyro":
            y = x[9:12]
        elif kind == "dvl":
            y = x[6:9] + ca.cross(x[9:12], arm)
        else:
            y = x
        jac = ca.densify(ca.jacobian(y, x))
        self.function = ca.Function(
            f"{kind}_measurement", [x], [ca.densify(y), jac], ["state"], ["y", "H"]
        )
        if self.function.has_free():
            raise RuntimeError(f"internal error: {kind}_measurement has free symbols")
        self.kind = kind
        self.angles = np.array(SENSOR_KINDS[kind].angles, dtype=bool)
        self.any_angle = bool(self.angles.any())
        self.linear = not ca.depends_on(jac, x)
        self.jacobian: np.ndarray | None = None
        self.offset = np.zeros(len(SENSOR_KINDS[kind].outputs))
        if self.linear:  # h(x) = H x + h(0), in numpy
            self.offset = np.asarray(self.function(np.zeros(12))[0], dtype=float).reshape(-1)
            self.jacobian = np.array(ca.DM(ca.evalf(jac)), dtype=float)
            self.jacobian.setflags(write=False)

    def evaluate(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(h(state), H(state))`` at a 12-vector."""
        if self.jacobian is not None:
            return self.jacobian @ state[:12] + self.offset, self.jacobian
        y, jac = self.function(state[:12])
        return np.asarray(y, dtype=float).reshape(-1), np.asarray(jac, dtype=float)

    def evaluate_rows(self, states: np.ndarray) -> np.ndarray:
        """``h`` of each row of ``states`` (k, 12): shape (k, n_outputs)."""
        if self.jacobian is not None:
            return states[:, :12] @ self.jacobian.T + self.offset
        out = self.function.map(states.shape[0])(states[:, :12].T)[0]
        return np.asarray(out, dtype=float).T.reshape(states.shape[0], -1)


@functools.lru_cache(maxsize=64)
def measurement_model(kind: str, lever_arm: Vector3 = (0.0, 0.0, 0.0)) -> MeasurementModel:
    """The :class:`MeasurementModel` of a kind and lever arm, built once per process."""
    check_choice("kind", kind, SENSOR_KINDS)
    return MeasurementModel(kind, tuple(float(v) for v in lever_arm))  # type: ignore[arg-type]


def _wrap(angle: np.ndarray) -> np.ndarray:
    return angle - 2 * np.pi * np.ceil((angle - np.pi) / (2 * np.pi))


def _wrap_at(values: np.ndarray, indices: Sequence[int]) -> None:
    """:func:`_wrap` of ``values[indices]``, in place, element by element in Python
    arithmetic (the same IEEE operations: ``math.ceil`` of a finite float is exact, and
    a zero ceiling gets the sign ``np.ceil`` gives it); a non-finite element goes through
    numpy, as before."""
    two_pi = 2 * np.pi
    for i in indices:
        a = float(values[i])
        if math.isfinite(a):
            x = (a - np.pi) / two_pi
            c = float(math.ceil(x)) or math.copysign(0.0, x)  # ceil(-0.5) is -0.0
            values[i] = a - two_pi * c
        else:
            values[i : i + 1] = _wrap(values[i : i + 1])


class SensorSchedule:
    """The samples of one run: when each sensor samples, its noise and its drop-outs.

    Made by :meth:`SensorSuite.schedule`.  The draws do not depend on the
    trajectory, so they are made up front; :meth:`measurements` adds them to
    ``h`` of the true states as the run produces them.

    Attributes
    ----------
    suite : SensorSuite
    steps : dict of str to numpy.ndarray
        Plant-step indices (0 .. n_steps) at which each sensor samples.
    missing : dict of str to numpy.ndarray of bool
        Which of those samples are lost.
    """

    def __init__(self, suite: SensorSuite, n_steps: int, dt: float, seed: Any) -> None:
        self.suite = suite
        self.dt = float(dt)
        root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        children = root.spawn(len(suite))
        self.steps: dict[str, np.ndarray] = {}
        self.missing: dict[str, np.ndarray] = {}
        self._noise: dict[str, np.ndarray] = {}
        events: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for order, (name, child) in enumerate(zip(suite.names, children, strict=True)):
            sensor = suite[name]
            rng = np.random.default_rng(child)
            count = math.floor(n_steps * self.dt * sensor.rate + 1e-9) + 1
            idx = np.unique(np.round(np.arange(count) / (sensor.rate * self.dt)).astype(np.int64))
            idx = idx[idx <= n_steps]
            missing = rng.random(idx.size) < sensor.dropout
            missing[idx == 0] = False  # the run starts once every sensor has reported
            self.steps[name] = idx
            self.missing[name] = missing
            self._noise[name] = rng.standard_normal((idx.size, len(sensor.outputs))) * sensor.std
            kept = np.nonzero(~missing)[0]
            events.append((idx[kept], np.full(kept.size, order), kept))
        step = np.concatenate([e[0] for e in events])
        which = np.concatenate([e[1] for e in events])
        sample = np.concatenate([e[2] for e in events])
        order_of = np.lexsort((which, step))  # by time, then by the suite's order
        self._event_step = step[order_of]
        self._event_sensor = which[order_of]
        self._event_sample = sample[order_of]
        self._models = [suite[name].model() for name in suite.names]
        # what measurements() reads, as Python lists: no numpy call per sample
        self._names = suite.names
        self._steps_list: list[int] = self._event_step.tolist()
        self._events = list(
            zip(self._steps_list, self._event_sensor.tolist(), self._event_sample.tolist(),
                strict=True)
        )  # fmt: skip
        self._angles = [tuple(int(i) for i in np.flatnonzero(m.angles)) for m in self._models]

    def measurements(self, first: int, last: int, states: np.ndarray) -> list[Measurement]:
        """The samples taken at plant steps ``first .. last`` (inclusive), in time order.

        Parameters
        ----------
        first, last : int
            Plant-step indices.
        states : numpy.ndarray, shape (last - first + 1, 12)
            The true 12-vectors at those steps.

        Returns
        -------
        list of Measurement
            Ordered by time, then by the suite's order; lost samples left out.
        """
        steps = self._steps_list  # np.searchsorted's side="left" is bisect_left
        lo, hi = bisect.bisect_left(steps, first), bisect.bisect_left(steps, last + 1)
        names = self._names
        out: list[Measurement] = []
        for step, which, sample in self._events[lo:hi]:
            name = names[which]
            value, _ = self._models[which].evaluate(states[step - first])
            value = value + self._noise[name][sample]
            _wrap_at(value, self._angles[which])
            out.append(Measurement(name, step * self.dt, value))
        return out

    def counts(self) -> dict[str, dict[str, int]]:
        """Samples scheduled and lost per sensor."""
        return {
            name: {"scheduled": int(self.steps[name].size), "lost": int(self.missing[name].sum())}
            for name in self.suite.names
        }
