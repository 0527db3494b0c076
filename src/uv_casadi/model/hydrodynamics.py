"""Hydrodynamic estimates from the hull geometry (the "real environment").

The paper defers hydrodynamics to a later publication; these are the
standard first estimates of Fossen (2021) for a slender body of revolution.

Added mass
    The hull (ERRATA.md point 7: a cylinder of length L = 1.2 m and radius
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
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "BODY_LIFT_POSITION_DEFAULT",
    "CD_AXIAL_DEFAULT",
    "CD_CROSSFLOW_DEFAULT",
    "CL_BODY_DEFAULT",
    "ROLL_DAMPING_RATIO_DEFAULT",
    "hull_strips",
    "lamb_k_factors",
    "spheroid_added_mass",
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
