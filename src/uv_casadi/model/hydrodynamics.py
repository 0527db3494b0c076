"""Hydrodynamic estimates from the hull geometry (the "real environment").

The paper defers hydrodynamics to a later publication; these are the
standard first estimates of Fossen (2021) for a slender body of revolution.

Added mass
    The hull (docs/theory.md, correction 7: a cylinder of length L = 1.2 m and radius
    0.1 m) is represented by the prolate spheroid of the same length and
    diameter, semi-axes a = L/2 and b = D/2, whose potential-flow added mass
    is known in closed form through Lamb's k-factors (Lamb, *Hydrodynamics*,
    1932, sec. 373; Fossen 2021, sec. 6.4.1; Imlay 1961)::

        e  = sqrt(1 - (b/a)^2)
        a0 = 2 (1 - e^2) / e^3 * (ln((1 + e)/(1 - e)) / 2 - e)
        b0 = 1/e^2 - (1 - e^2) / (2 e^3) * ln((1 + e)/(1 - e))
        k1 = a0 / (2 - a0),   k2 = b0 / (2 - b0)
        k' = e^4 (b0 - a0) / ((2 - e^2) (2 e^2 - (2 - e^2)(b0 - a0)))

    with the spheroid's displaced mass m_s = 4/3 pi rho a b^2 and moment of
    inertia I_s = 4/15 pi rho a b^2 (a^2 + b^2)::

        M_A = diag(k1 m_s, k2 m_s, k2 m_s, 0, k' I_s, k' I_s)

    (-X_udot, -Y_vdot, ...; a body of revolution has no roll added inertia in
    potential flow).

Damping
    Linear terms, then axial drag ``X = -1/2 rho C_D,axial A_front |u_r| u_r`` and viscous
    cross-flow drag per unit length ``-1/2 rho C_D,c D |v(x)| v(x)`` of the
    local sway and heave velocities v(x) = v_r + x r, w(x) = w_r - x q,
    integrated over the hull length with Gauss-Legendre rules on the fore and
    aft halves (exact for pure translation and pure rotation, since |x| is a
    polynomial on each half), plus the body lift of the hull at an angle of
    attack, 1/2 rho d^2 c_L |u| v at its centre of pressure.  The rule's
    weights add up to the hull length
    exactly; a rule of strips that spans more than the hull (21 strips of
    L/20 cover 1.05 L) overstates the sway force by 5 % and the yaw moment by
    about 21 %.

A second added-mass estimate: strip theory over a Myring hull
    The hull's profile r(s) (s from the nose tip aft) is Myring's nose, a
    cylindrical midbody and Myring's tail (Myring 1976; Prestero 2001,
    ch. 2), both possibly cut short by an offset (the REMUS 100's blunt nose
    and propeller hub)::

        nose, 0 <= s <= a - a_off:
            r = D/2 [1 - ((s + a_off - a) / a)^2]^(1/n)
        midbody: r = D/2
        tail, l_f = L - (c - c_off) <= s <= L, t = s - l_f:
            r = D/2 - (3 D / (2 c^2) - tan(theta) / c) t^2
                    + (D / c^3 - tan(theta) / c^2) t^3

    with nose length a, tail length c, offsets a_off, c_off, nose shape n (2:
    elliptical), tail half-angle theta at the (uncut) tip and overall length
    L; the midbody is what remains, L - (a - a_off) - (c - c_off).  a = c = 0
    is the cylinder of length L the cross-flow drag integrates.  Each section
    of the hull is a circle, whose two-dimensional added mass is rho pi r^2
    (coefficient 1), so that (Newman 1977, ch. 4, slender bodies; Prestero 2001, ch. 3)::

        -Y_vdot = -Z_wdot = rho int pi r^2 ds = rho V
        -M_qdot = -N_rdot = rho int (x_c - s)^2 pi r^2 ds

    about the hull's centre of volume x_c, where :class:`MyringHull` places
    the body origin: there the coupling terms -Y_rdot = rho int x pi r^2 dx
    vanish, and a diagonal M_A is exact for the hull.  Strip theory gives no
    axial added mass: -X_udot is the spheroid's of the same length and
    diameter (as Prestero's), and -K_pdot = 0 (a body of revolution).  On a
    real hull the spheroid is low: it holds 2/3 of the volume of the
    cylinder around it, a Myring hull more (the REMUS 100's, 83 %).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = [
    "BODY_LIFT_POSITION_DEFAULT",
    "CD_AXIAL_DEFAULT",
    "CD_CROSSFLOW_DEFAULT",
    "CL_BODY_DEFAULT",
    "ROLL_DAMPING_RATIO_DEFAULT",
    "MyringHull",
    "hull_strips",
    "lamb_k_factors",
    "spheroid_added_mass",
    "strip_added_mass",
]

CD_CROSSFLOW_DEFAULT = 1.1
"""Cross-flow drag coefficient of a circular cylinder, subcritical Reynolds
number (Hoerner, *Fluid-Dynamic Drag*, 1965, ch. 3; the value Fossen 2021
uses for slender hulls)."""

CD_AXIAL_DEFAULT = 0.3
"""Axial drag coefficient on the frontal area pi r^2.  A chosen value for a
cylinder of L/D = 6 with rounded nose and blunt, thruster-carrying stern:
between a streamlined torpedo (about 0.1-0.2) and a flat-ended cylinder
(about 0.8) in Hoerner 1965, ch. 3 and 13.  Overridable."""

CL_BODY_DEFAULT = 1.2
"""Body-lift coefficient c_L of a slender body of revolution on d^2 (Hoerner,
*Fluid-Dynamic Lift*, 1985, ch. 19, as Prestero 2001 used for REMUS):
normal force 1/2 rho d^2 c_L u v at small angles of attack.  Without it the
hull's cross-flow drag has no slope at zero sideslip, and sway and heave
velocity decouple from the thrusters at cruise."""

BODY_LIFT_POSITION_DEFAULT = -0.15
"""Centre of pressure of the body lift, as a fraction of the hull length
from the CG (negative: aft).  Hoerner puts it near 0.6-0.7 L from the nose
of a body of revolution; 0.65 L from the nose is 0.15 L aft of mid-length."""

ROLL_DAMPING_RATIO_DEFAULT = 0.1
"""Damping ratio of the roll mode used for the default linear roll damping.
A finless smooth hull has almost none (skin friction only) and the paper
gives no data: 10 % of critical is a chosen value that keeps roll from
ringing for ever.  Overridable through ``damping_linear``."""


def lamb_k_factors(length: float, diameter: float) -> tuple[float, float, float, float]:
    """Eccentricity and Lamb's k-factors of a prolate spheroid.

    Parameters
    ----------
    length, diameter : float
        Major and minor axes (m); length > diameter.

    Returns
    -------
    e, k1, k2, k_prime : float
        Eccentricity, and the axial, transverse and rotational k-factors.
    """
    if not (length > diameter > 0):
        raise ValueError(
            f"a prolate spheroid needs length > diameter > 0, got {length}, {diameter}"
        )
    a, b = length / 2, diameter / 2
    e = math.sqrt(1 - (b / a) ** 2)
    log = math.log((1 + e) / (1 - e))
    alpha0 = 2 * (1 - e**2) / e**3 * (0.5 * log - e)
    beta0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * log
    k1 = alpha0 / (2 - alpha0)
    k2 = beta0 / (2 - beta0)
    k_prime = e**4 * (beta0 - alpha0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (beta0 - alpha0)))
    return e, k1, k2, k_prime


def spheroid_added_mass(length: float, diameter: float, rho: float) -> np.ndarray:
    """Diagonal of M_A (kg, kg, kg, kg m^2, kg m^2, kg m^2) of a prolate spheroid.

    ``[k1 m_s, k2 m_s, k2 m_s, 0, k' I_s, k' I_s]``, see the module docstring.
    """
    _, k1, k2, kp = lamb_k_factors(length, diameter)
    a, b = length / 2, diameter / 2
    m_s = 4 / 3 * math.pi * rho * a * b**2
    i_s = 4 / 15 * math.pi * rho * a * b**2 * (a**2 + b**2)
    return np.array([k1 * m_s, k2 * m_s, k2 * m_s, 0.0, kp * i_s, kp * i_s])


def hull_strips(length: float, points_per_half: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre stations x (m) and weights (m) over the hull, fore and aft halves.

    The hull spans x in [-L/2, L/2] about the body origin; the weights add up
    to L, and ``sum(w |x|^k)`` is exact for k < 2 points_per_half.
    """
    nodes, weights = np.polynomial.legendre.leggauss(points_per_half)
    half = length / 2
    x_aft = -half / 2 + half / 2 * nodes  # [-L/2, 0]
    x_fore = half / 2 + half / 2 * nodes  # [0, L/2]
    w = np.concatenate([weights, weights]) * half / 2
    return np.concatenate([x_aft, x_fore]), w


GAUSS_POINTS_PER_SECTION = 48
"""Gauss-Legendre points on each of the hull's three sections in :class:`MyringHull`.

Exact for the midbody and the tail (polynomials of degree 0 and 6 in r^2,
8 with the moment arm) and for the elliptical nose (n = 2); for another
nose shape the integrand's root at an uncut tip limits the rule to a few
1e-6 of the nose's share (measured against adaptive quadrature: 4e-9 for
n = 1.5, 4e-7 for n = 3, 3e-6 for n = 5)."""


@dataclass(frozen=True)
class MyringHull:
    """A Myring nose-midbody-tail hull of revolution (see the module docstring).

    Parameters
    ----------
    length : float
        Overall length L (m), nose tip to tail end (after the offsets).
    diameter : float
        Maximum (midbody) diameter D (m).
    nose_length, tail_length : float
        Myring's a and c (m), before the offsets; 0 for none (a flat end).
    nose_offset, tail_offset : float
        a_off, c_off (m): how much of the nose and tail is cut off (0 <= a_off <
        a, likewise for the tail).
    nose_shape : float
        Myring's n (> 0): 2 is an elliptical nose, larger is blunter.
    tail_angle : float
        Myring's theta (rad): the half-angle of the tail at its uncut tip,
        0 <= tan(theta) <= 3 D / (2 c) (beyond, the tail's radius would first
        grow: no Myring tail).

    Raises
    ------
    InputError
        On a profile that is no hull, naming the field (``MyringHull.tail_angle``).
    """

    length: float
    diameter: float
    nose_length: float = 0.0
    tail_length: float = 0.0
    nose_offset: float = 0.0
    tail_offset: float = 0.0
    nose_shape: float = 2.0
    tail_angle: float = 0.0

    def __post_init__(self) -> None:
        check_myring(
            self.length, self.diameter, self.nose_length, self.tail_length, self.nose_offset,
            self.tail_offset, self.nose_shape, self.tail_angle, prefix="MyringHull.",
        )  # fmt: skip

    @property
    def nose_end(self) -> float:
        """Where the nose meets the midbody, s (m) from the nose tip."""
        return self.nose_length - self.nose_offset

    @property
    def tail_start(self) -> float:
        """Where the midbody meets the tail, s (m) from the nose tip (Myring's l_f)."""
        return self.length - (self.tail_length - self.tail_offset)

    @property
    def midbody_length(self) -> float:
        """Length of the cylindrical midbody, b (m)."""
        return self.tail_start - self.nose_end

    def radius(self, s: np.ndarray | float) -> np.ndarray:
        """Radius r(s) (m) at s (m) aft of the nose tip, 0 <= s <= L; same shape as ``s``."""
        s = np.asarray(s, dtype=float)
        half = self.diameter / 2
        r = np.full(s.shape, half)
        a, c = self.nose_length, self.tail_length
        if a > 0:
            nose = s < self.nose_end
            xi = (s[nose] + self.nose_offset - a) / a
            r[nose] = half * np.maximum(1 - xi**2, 0.0) ** (1 / self.nose_shape)
        if c > 0:
            tail = s > self.tail_start
            t = s[tail] - self.tail_start
            tan = math.tan(self.tail_angle)
            d = self.diameter
            cubic = half - (3 * d / (2 * c**2) - tan / c) * t**2 + (d / c**3 - tan / c**2) * t**3
            r[tail] = np.maximum(cubic, 0.0)  # 0 at an uncut tip, to rounding
        return r

    def integrate(self, f: Callable[[np.ndarray], np.ndarray]) -> float:
        """int_0^L f(s) ds of a vectorised f, Gauss-Legendre on each section."""
        nodes, weights = np.polynomial.legendre.leggauss(GAUSS_POINTS_PER_SECTION)
        edges = (0.0, self.nose_end, self.tail_start, self.length)
        total = 0.0
        for lo, hi in itertools.pairwise(edges):
            if hi > lo:
                s = (lo + hi) / 2 + (hi - lo) / 2 * nodes
                total += float(np.sum(weights * f(s))) * (hi - lo) / 2
        return total

    @property
    def volume(self) -> float:
        """Displaced volume (m^3)."""
        return self.integrate(lambda s: math.pi * self.radius(s) ** 2)

    @property
    def centre_of_volume(self) -> float:
        """x_c: the centre of volume, s (m) aft of the nose tip (the body origin's place)."""
        return self.integrate(lambda s: s * math.pi * self.radius(s) ** 2) / self.volume

    def stations(self, s: np.ndarray | float) -> np.ndarray:
        """Body-frame x (m, forward positive) of the points s (m) aft of the nose tip."""
        return self.centre_of_volume - np.asarray(s, dtype=float)


def check_myring(
    length: float,
    diameter: float,
    nose_length: float,
    tail_length: float,
    nose_offset: float,
    tail_offset: float,
    nose_shape: float,
    tail_angle: float,
    prefix: str = "",
) -> None:
    """Refuse a Myring profile that is no hull, naming its field (``prefix + name``).

    The numbers must be finite; lengths and offsets >= 0, each offset less
    than its section's length (or 0 with no section); nose and tail (after the
    offsets) no longer than the hull; n > 0; 0 <= tan(theta) <= 3 D / (2 c).
    """
    values = {
        "length": length, "diameter": diameter, "nose_length": nose_length,
        "tail_length": tail_length, "nose_offset": nose_offset, "tail_offset": tail_offset,
        "nose_shape": nose_shape, "tail_angle": tail_angle,
    }  # fmt: skip
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(prefix + name, f"must be a number, got {value!r}")
        if not math.isfinite(value) or value < 0:
            raise InputError(prefix + name, f"must be a finite number >= 0, got {value!r}")
    for name in ("length", "diameter", "nose_shape"):
        if not values[name] > 0:
            raise InputError(prefix + name, f"must be positive, got {values[name]!r}")
    for section in ("nose", "tail"):
        full, cut = values[f"{section}_length"], values[f"{section}_offset"]
        if cut > 0 and not cut < full:
            raise InputError(
                prefix + f"{section}_offset",
                f"must be less than the {section}_length ({full:g} m): it cuts that much off "
                f"the {section}, got {cut:g} m",
            )
    ends = (nose_length - nose_offset) + (tail_length - tail_offset)
    if ends > length * (1 + 1e-12):
        raise InputError(
            prefix + "nose_length",
            f"and tail_length leave no midbody: nose and tail after their offsets are "
            f"{ends:g} m long, the hull {length:g} m",
        )
    if not tail_angle < math.pi / 2:
        raise InputError(prefix + "tail_angle", f"must be less than pi/2 rad, got {tail_angle!r}")
    if tail_length > 0 and math.tan(tail_angle) > 1.5 * diameter / tail_length * (1 + 1e-12):
        limit = math.atan(1.5 * diameter / tail_length)
        raise InputError(
            prefix + "tail_angle",
            f"must be at most {limit:.6g} rad (tan theta <= 3 D / (2 c) for a tail of "
            f"{tail_length:g} m and a diameter of {diameter:g} m; beyond, its radius would "
            f"grow aft first), got {tail_angle!r} rad",
        )


def strip_added_mass(hull: MyringHull, rho: float) -> np.ndarray:
    """Diagonal of M_A (kg, kg, kg, kg m^2, kg m^2, kg m^2) of a hull by strip theory.

    ``[k1 m_s, rho V, rho V, 0, J, J]`` with ``J = rho int (x_c - s)^2 pi r^2 ds``
    about the hull's centre of volume, and the axial term of the spheroid of
    the hull's length and diameter (see the module docstring).

    Parameters
    ----------
    hull : MyringHull
    rho : float
        Water density (kg/m^3), > 0.
    """
    if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not rho > 0:
        raise InputError("rho", f"must be a positive density (kg/m^3), got {rho!r}")
    transverse = rho * hull.volume
    xc = hull.centre_of_volume
    rotational = rho * hull.integrate(lambda s: (xc - s) ** 2 * math.pi * hull.radius(s) ** 2)
    axial = spheroid_added_mass(hull.length, hull.diameter, rho)[0]
    return np.array([axial, transverse, transverse, 0.0, rotational, rotational])
