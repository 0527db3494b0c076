"""The vehicle's numbers as one vector ``p``: the run-time input of every model Function.

:meth:`VehicleParams.to_vector` lays a vehicle's numbers out in the order of
:func:`parameter_layout`; :meth:`VehicleParams.from_vector` reads them back.
Entry names are the keys of the parameter file (``uv-casadi params``),
``table.key``, with an index for vectors: ``hydrodynamics.added_mass[1]``,
``thrusters.positions[2][0]``.  ``uv-casadi params --vector`` prints the
layout with the default vehicle's values.

What is a number and what is structure
--------------------------------------
Numbers (entries of ``p``, free to change without a new build or compile):
the rigid-body mass, inertias and centre of gravity; the hull's length and
radius, and its Myring profile (``hull.*``: nose and tail lengths, offsets,
nose shape, tail angle); gravity, density, buoyancy and the centre of
buoyancy; the thrusters' positions, directions, saturation bounds (+-inf
where unbounded), lag time constant, gain and offset; the added-mass
diagonal, the drag and lift coefficients, the linear damping and the
body-lift centre of pressure; the current.

Structure (a different value is a different model, built and compiled once
per structure): the model's terms and kinematics; the number of thrusters;
whether a thruster lag is on (it adds states); whether any thrust bound is
finite (the saturation's clip); the number of Gauss points of
the cross-flow integral (``strip_points``) and what it integrates
(``crossflow``: the cylinder, two intervals of strips, or the profile, four;
the profile's numbers are entries of ``p`` either way, so that every hull of
a structure shares its model and its compiled library); whether the centre
of gravity is at the origin (then the mass matrix is diagonal and the model
divides by its diagonal instead of multiplying by a full inverse).

Estimates are resolved when the vector is made: ``added_mass = None`` or
``"spheroid"`` (Lamb's spheroid) and ``"strip"`` (strip theory over the
hull's Myring profile), ``body_lift = "strip"`` (slender-body lift over the
profile, into ``hydrodynamics.cl_body`` and ``hydrodynamics.x_body_lift``),
the default linear (roll) damping, neutral buoyancy, the default centre of
buoyancy and body-lift position, and the paper's thruster layout enter ``p``
as the numbers they stand for.  Changing ``geometry.length`` or a
``hull.*`` entry in ``p`` re-integrates the strip cross-flow drag, but does
not re-estimate the added mass or the body lift: change those too, or build
the vector from a :class:`VehicleParams` with the new hull.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..validation import check_vector

if TYPE_CHECKING:
    from .params import VehicleParams

__all__ = ["STRUCTURAL_PARAMS", "ParameterEntry", "ParameterLayout", "parameter_layout"]


@dataclass(frozen=True)
class ParameterEntry:
    """One named group of entries of ``p``.

    Attributes
    ----------
    key : str
        ``table.key`` of the parameter file.
    unit : str
        SI unit of each entry.
    shape : tuple of int
        ``()`` for a number, ``(n,)`` for a vector, ``(n, 3)`` for the
        thrusters' positions and directions.
    start : int
        Index of its first entry in ``p``.
    description : str
        What it is.
    """

    key: str
    unit: str
    shape: tuple[int, ...]
    start: int
    description: str

    @functools.cached_property
    def size(self) -> int:
        """Number of entries."""
        return int(np.prod(self.shape)) if self.shape else 1

    @property
    def slice(self) -> slice:
        """Where it sits in ``p``."""
        return slice(self.start, self.start + self.size)

    def names(self) -> list[str]:
        """The names of its entries, e.g. ``["rigid_body.r_g[0]", ...]``."""
        if not self.shape:
            return [self.key]
        if len(self.shape) == 1:
            return [f"{self.key}[{i}]" for i in range(self.shape[0])]
        return [f"{self.key}[{i}][{j}]" for i in range(self.shape[0]) for j in range(self.shape[1])]


# (key, unit, shape as a function of the thruster count, description, value of a VehicleParams)
_SPEC: tuple[tuple[str, str, Callable[[int], tuple[int, ...]], str, Callable[..., Any]], ...] = (
    ("rigid_body.mass", "kg", lambda n: (), "mass m, eq. 21", lambda p: p.mass),
    ("rigid_body.Ixx", "kg m^2", lambda n: (), "roll inertia about the CG", lambda p: p.Ixx),
    ("rigid_body.Iyy", "kg m^2", lambda n: (), "pitch inertia about the CG", lambda p: p.Iyy),
    ("rigid_body.Izz", "kg m^2", lambda n: (), "yaw inertia about the CG", lambda p: p.Izz),
    ("rigid_body.r_g", "m", lambda n: (3,), "centre of gravity, body frame", lambda p: p.r_g),
    ("geometry.length", "m", lambda n: (), "hull length", lambda p: p.length),
    ("geometry.hull_radius", "m", lambda n: (), "hull radius", lambda p: p.hull_radius),
    ("hull.nose_length", "m", lambda n: (), "Myring nose length a (strip cross-flow)",
     lambda p: p.nose_length),
    ("hull.tail_length", "m", lambda n: (), "Myring tail length c", lambda p: p.tail_length),
    ("hull.nose_offset", "m", lambda n: (), "cut off the nose tip", lambda p: p.nose_offset),
    ("hull.tail_offset", "m", lambda n: (), "cut off the tail tip", lambda p: p.tail_offset),
    ("hull.nose_shape", "-", lambda n: (), "Myring n", lambda p: p.nose_shape),
    ("hull.tail_angle", "rad", lambda n: (), "Myring theta", lambda p: p.tail_angle),
    ("hydrostatics.g", "m/s^2", lambda n: (), "gravity", lambda p: p.g),
    ("hydrostatics.rho", "kg/m^3", lambda n: (), "water density", lambda p: p.rho),
    ("hydrostatics.buoyancy", "N", lambda n: (), "buoyancy B", lambda p: p.buoyancy_force),
    ("hydrostatics.r_b", "m", lambda n: (3,), "centre of buoyancy, body frame",
     lambda p: p.center_of_buoyancy),
    ("thrusters.positions", "m", lambda n: (n, 3), "thruster positions, body frame",
     lambda p: p.thruster_layout.positions),
    ("thrusters.directions", "-", lambda n: (n, 3), "unit thrust directions",
     lambda p: p.thruster_layout.directions),
    ("thrusters.thrust_min", "N", lambda n: (n,), "saturation, lower (-inf: none)",
     lambda p: p.thrust_bounds[0]),
    ("thrusters.thrust_max", "N", lambda n: (n,), "saturation, upper (inf: none)",
     lambda p: p.thrust_bounds[1]),
    ("thrusters.time_constant", "s", lambda n: (), "thrust lag (0: none; structure)",
     lambda p: p.thruster_time_constant),
    ("thrusters.gain", "-", lambda n: (n,), "delivered = gain x commanded + offset",
     lambda p: p.thrust_gain),
    ("thrusters.offset", "N", lambda n: (n,), "thrust offset", lambda p: p.thrust_offset),
    ("hydrodynamics.added_mass", "kg, kg m^2", lambda n: (6,), "diagonal of M_A",
     lambda p: p.added_mass_diagonal),
    ("hydrodynamics.cd_axial", "-", lambda n: (), "axial drag on pi r^2", lambda p: p.cd_axial),
    ("hydrodynamics.cd_crossflow", "-", lambda n: (), "cross-flow drag of the section",
     lambda p: p.cd_crossflow),
    ("hydrodynamics.damping_linear", "N s/m, N m s/rad", lambda n: (6,),
     "linear damping -[X_u, Y_v, Z_w, K_p, M_q, N_r]", lambda p: p.linear_damping),
    ("hydrodynamics.cl_body", "-", lambda n: (), "body lift on d^2",
     lambda p: p.body_lift_coefficient),
    ("hydrodynamics.x_body_lift", "m", lambda n: (), "body-lift centre of pressure from the CG",
     lambda p: p.body_lift_position),
    ("environment.current", "m/s", lambda n: (3,), "current, NED", lambda p: p.current),
)  # fmt: skip


STRUCTURAL_PARAMS: tuple[str, ...] = (
    "thrusters.time_constant", "thrusters.thrust_min", "thrusters.thrust_max",
    "thrusters.directions", "rigid_body.r_g",
)  # fmt: skip
"""The keys of ``p`` that decide a model's structure (its states, its saturation, the form of
its thrust map and of its rigid-body mass; :func:`~uv_casadi.model.vehicle.build_model`): a
compiled problem built for one structure takes any other entry as an input."""


@dataclass(frozen=True)
class ParameterLayout:
    """The order, names and units of the entries of ``p`` for ``n_thrusters``.

    Use :func:`parameter_layout` to get one.
    """

    n_thrusters: int
    entries: tuple[ParameterEntry, ...]

    @functools.cached_property
    def size(self) -> int:
        """Length of ``p``."""
        return self.entries[-1].start + self.entries[-1].size

    @functools.cached_property
    def _finite_required(self) -> np.ndarray:
        """Which entries of ``p`` must be finite: all but the thrust bounds (read-only)."""
        mask = np.ones(self.size, dtype=bool)
        for key in ("thrusters.thrust_min", "thrusters.thrust_max"):
            mask[self.entry(key).slice] = False
        mask.setflags(write=False)
        return mask

    def names(self) -> list[str]:
        """Every entry's name, in order (length :attr:`size`)."""
        return [name for e in self.entries for name in e.names()]

    def units(self) -> list[str]:
        """Every entry's unit, in order."""
        return [e.unit for e in self.entries for _ in range(e.size)]

    def entry(self, key: str) -> ParameterEntry:
        """The entry of a key (``"hydrodynamics.cd_axial"``)."""
        for e in self.entries:
            if e.key == key:
                return e
        raise InputError(
            "key", f"must be one of {', '.join(e.key for e in self.entries)}, got {key!r}"
        )

    def index(self, name: str) -> int:
        """Index in ``p`` of one entry: ``"rigid_body.mass"``, ``"hydrodynamics.added_mass[1]"``.

        Raises
        ------
        InputError
            On an unknown name, naming the known keys.
        """
        names = self.names()
        if name in names:
            return names.index(name)
        key = name.split("[", 1)[0]
        e = self.entry(key)
        raise InputError(
            "name", f"must name one entry of {key}: {', '.join(e.names())}; got {name!r}"
        )

    def indices(self, names: Sequence[str]) -> list[int]:
        """Indices of several entries; a vector key without an index stands for all its entries."""
        out: list[int] = []
        for name in names:
            if "[" not in name and any(e.key == name and e.shape for e in self.entries):
                out.extend(range(self.entry(name).slice.start, self.entry(name).slice.stop))
            else:
                out.append(self.index(name))
        return out

    def check(self, p: Any, name: str = "p") -> np.ndarray:
        """``p`` as a float array of length :attr:`size` (NaN refused; +-inf only in bounds)."""
        arr = check_vector(name, p, self.size, finite=False)
        inf = ~np.isfinite(arr) & self._finite_required
        if inf.any():
            bad = [self.names()[i] for i in np.nonzero(inf)[0]]
            raise InputError(name, f"must be finite but for the thrust bounds, got inf in {bad}")
        return arr

    def describe(self, p: Any | None = None) -> list[dict[str, Any]]:
        """JSON-ready rows ``{"index", "name", "unit", "value"}`` (value when ``p`` is given)."""
        rows = []
        values = None if p is None else np.asarray(p, dtype=float).reshape(-1)
        for i, (nm, unit) in enumerate(zip(self.names(), self.units(), strict=True)):
            row: dict[str, Any] = {"index": i, "name": nm, "unit": unit}
            if values is not None:
                row["value"] = float(values[i])
            rows.append(row)
        return rows


_LAYOUTS: dict[int, ParameterLayout] = {}


def parameter_layout(n_thrusters: int = 4) -> ParameterLayout:
    """The layout of ``p`` for a vehicle with ``n_thrusters`` thrusters (4: the paper's)."""
    layout = _LAYOUTS.get(n_thrusters)
    if layout is None:
        entries = []
        start = 0
        for key, unit, shape, description, _ in _SPEC:
            e = ParameterEntry(key, unit, shape(n_thrusters), start, description)
            entries.append(e)
            start += e.size
        layout = _LAYOUTS[n_thrusters] = ParameterLayout(n_thrusters, tuple(entries))
    return layout


def params_to_vector(params: VehicleParams) -> np.ndarray:
    """The vector ``p`` of a vehicle (estimates resolved), in :func:`parameter_layout` order."""
    parts = [np.asarray(value(params), dtype=float).reshape(-1) for *_, value in _SPEC]
    return np.concatenate(parts)


def params_from_vector(p: Any, like: VehicleParams | None = None) -> VehicleParams:
    """A :class:`VehicleParams` with the numbers of ``p``.

    Parameters
    ----------
    p : array (layout size,)
    like : VehicleParams, optional
        Gives what ``p`` does not hold (the structure: ``strip_points``; and
        the unused ``r1``, ``r2``, ``d``, ``h_cb``, ``h_thruster``).  Default
        the paper's vehicle; its thruster count must match ``p``'s.

    Returns
    -------
    VehicleParams
        With every estimate explicit (added mass, linear damping, buoyancy,
        centre of buoyancy, body-lift position, thruster layout), so that its
        :meth:`~VehicleParams.to_vector` gives ``p`` back.
    """
    from .params import ThrusterLayout, VehicleParams

    base = VehicleParams() if like is None else like
    layout = parameter_layout(base.n_thrusters)
    arr = layout.check(p)

    def get(key: str) -> np.ndarray:
        return arr[layout.entry(key).slice]

    def num(key: str) -> float:
        return float(get(key)[0])

    def vec(key: str) -> tuple[float, ...]:
        return tuple(float(v) for v in get(key))

    n = base.n_thrusters
    positions = tuple(
        tuple(float(v) for v in row) for row in get("thrusters.positions").reshape(n, 3)
    )
    directions = tuple(
        tuple(float(v) for v in row) for row in get("thrusters.directions").reshape(n, 3)
    )
    return base.replace(
        mass=num("rigid_body.mass"), Ixx=num("rigid_body.Ixx"), Iyy=num("rigid_body.Iyy"),
        Izz=num("rigid_body.Izz"), r_g=vec("rigid_body.r_g"),
        length=num("geometry.length"), hull_radius=num("geometry.hull_radius"),
        nose_length=num("hull.nose_length"), tail_length=num("hull.tail_length"),
        nose_offset=num("hull.nose_offset"), tail_offset=num("hull.tail_offset"),
        nose_shape=num("hull.nose_shape"), tail_angle=num("hull.tail_angle"),
        g=num("hydrostatics.g"), rho=num("hydrostatics.rho"),
        buoyancy=num("hydrostatics.buoyancy"), r_b=vec("hydrostatics.r_b"),
        thrusters=ThrusterLayout(positions=positions, directions=directions),  # type: ignore[arg-type]
        thrust_min=vec("thrusters.thrust_min"), thrust_max=vec("thrusters.thrust_max"),
        thruster_time_constant=num("thrusters.time_constant"),
        thrust_gain=vec("thrusters.gain"), thrust_offset=vec("thrusters.offset"),
        added_mass=vec("hydrodynamics.added_mass"), cd_axial=num("hydrodynamics.cd_axial"),
        cd_crossflow=num("hydrodynamics.cd_crossflow"),
        damping_linear=vec("hydrodynamics.damping_linear"), cl_body=num("hydrodynamics.cl_body"),
        body_lift="hoerner",
        x_body_lift=num("hydrodynamics.x_body_lift"), current=vec("environment.current"),
    )  # fmt: skip
