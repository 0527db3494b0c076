"""The Myring hull and its strip-theory added mass, against closed forms and another quadrature."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.integrate import quad

from uv_casadi import InputError, VehicleParams
from uv_casadi.model import params_from_toml, params_to_toml
from uv_casadi.model.hydrodynamics import MyringHull, spheroid_added_mass, strip_added_mass

ROUNDING = 1e-12  # a Gauss rule exact for the integrand, against the closed form
QUADRATURE = 1e-6  # 48 Gauss points on a nose of n = 3 (a root at its tip) against adaptive quad
PROFILE = 1e-9  # the profile's value and slope where its sections meet
SLOPE = 1e-5  # a central difference of step 1e-6 m on the tail's cubic
RHO = 1025.0
# a hull of the REMUS 100's proportions, without offsets (a pointed tail)
SHARP = MyringHull(1.3, 0.2, nose_length=0.2, tail_length=0.5, nose_shape=2.0, tail_angle=0.4)


def test_a_hull_without_nose_or_tail_is_the_cylinder() -> None:
    """-Y_vdot = rho pi r^2 L and -M_qdot = rho pi r^2 L^3 / 12; -X_udot is the spheroid's."""
    length, radius = 1.2, 0.1
    hull = MyringHull(length, 2 * radius)
    a = strip_added_mass(hull, RHO)
    section = RHO * math.pi * radius**2
    pitch = section * length**3 / 12
    axial = spheroid_added_mass(length, 2 * radius, RHO)[0]
    expected = [axial, section * length, section * length, 0.0, pitch, pitch]
    np.testing.assert_allclose(a, expected, rtol=ROUNDING, atol=0)
    assert hull.centre_of_volume == pytest.approx(length / 2, rel=ROUNDING, abs=0)
    # and VehicleParams' "strip" estimate is this one of its own hull
    p = VehicleParams(added_mass="strip")
    np.testing.assert_allclose(p.added_mass_diagonal, expected, rtol=ROUNDING, atol=0)


def _polynomial_hull(hull: MyringHull) -> list[tuple[float, float, Polynomial]]:
    """The sections of an offset-free hull with an elliptical nose as (start, end, r^2(s)),
    each r^2 a polynomial in s, written out from Myring's formulas anew."""
    d, a, c = hull.diameter, hull.nose_length, hull.tail_length
    lf = hull.length - c
    tan = math.tan(hull.tail_angle)
    xi = Polynomial([-1.0, 1 / a])  # (s - a) / a
    nose = (d / 2) ** 2 * (1 - xi**2)
    t = Polynomial([-lf, 1.0])
    tail_r = d / 2 - (3 * d / (2 * c**2) - tan / c) * t**2 + (d / c**3 - tan / c**2) * t**3
    return [(0.0, a, nose), (a, lf, Polynomial([(d / 2) ** 2])), (lf, hull.length, tail_r**2)]


def _exact(sections: list[tuple[float, float, Polynomial]], weight: Polynomial) -> float:
    total = 0.0
    for lo, hi, r2 in sections:
        antiderivative = (math.pi * weight * r2).integ()
        total += antiderivative(hi) - antiderivative(lo)
    return total


def test_strip_added_mass_against_exact_polynomial_integrals() -> None:
    """An elliptical nose, a cylinder and a cubic tail: r^2 is a polynomial on each section,
    integrated exactly; the volume, centre of volume and both added masses agree."""
    sections = _polynomial_hull(SHARP)
    volume = _exact(sections, Polynomial([1.0]))
    xc = _exact(sections, Polynomial([0.0, 1.0])) / volume
    inertia = _exact(sections, Polynomial([-xc, 1.0]) ** 2)
    # half an ellipsoid of revolution is the nose: 2/3 pi r^2 a
    nose = _exact(sections[:1], Polynomial([1.0]))
    assert nose == pytest.approx(2 / 3 * math.pi * 0.1**2 * 0.2, rel=ROUNDING, abs=0)
    assert SHARP.volume == pytest.approx(volume, rel=ROUNDING, abs=0)
    assert SHARP.centre_of_volume == pytest.approx(xc, rel=ROUNDING, abs=0)
    a = strip_added_mass(SHARP, RHO)
    assert a[1] == a[2] == pytest.approx(RHO * volume, rel=ROUNDING, abs=0)
    assert a[4] == a[5] == pytest.approx(RHO * inertia, rel=ROUNDING, abs=0)
    assert a[3] == 0.0


@pytest.mark.parametrize(("offset", "shape"), [(0.0, 3.0), (0.0, 5.0), (0.02, 3.0)])
def test_a_blunter_nose_against_adaptive_quadrature(offset: float, shape: float) -> None:
    """n = 3 and 5, cut or with a root at the tip: the rule against scipy's adaptive
    quadrature of the same r(s)."""
    hull = MyringHull(1.3, 0.2, nose_length=0.2, tail_length=0.5, nose_offset=offset,
                      tail_offset=2 * offset, nose_shape=shape, tail_angle=0.4)  # fmt: skip
    breaks = [hull.nose_end, hull.tail_start]

    def area(s: float) -> float:
        return math.pi * float(hull.radius(s)) ** 2

    volume = quad(area, 0, hull.length, points=breaks, epsabs=0, epsrel=1e-12, limit=200)[0]
    xc = quad(lambda s: s * area(s), 0, hull.length, points=breaks, epsabs=0, epsrel=1e-12,
              limit=200)[0] / volume  # fmt: skip
    assert hull.volume == pytest.approx(volume, rel=QUADRATURE, abs=0)
    assert hull.centre_of_volume == pytest.approx(xc, rel=QUADRATURE, abs=0)


def test_the_profile_is_myrings() -> None:
    """Continuous radius and slope where the sections meet, zero radius and slope -tan(theta)
    at an uncut tail's tip, never growing aft of the midbody, D/2 at most."""
    s = np.linspace(0, SHARP.length, 2001)
    r = SHARP.radius(s)
    assert np.all(r >= 0) and np.all(r <= SHARP.diameter / 2)
    assert np.all(np.diff(r[s >= SHARP.nose_end]) <= 0)
    for edge in (SHARP.nose_end, SHARP.tail_start):
        near = SHARP.radius(np.array([edge - 1e-12, edge + 1e-12]))
        np.testing.assert_allclose(near, SHARP.diameter / 2, rtol=0, atol=PROFILE)
    end = SHARP.length
    assert float(SHARP.radius(end)) == pytest.approx(0.0, rel=0, abs=PROFILE)
    h = 1e-6
    slope = (SHARP.radius(end - h / 2) - SHARP.radius(end - 3 * h / 2)) / h
    assert float(slope) == pytest.approx(-math.tan(0.4), rel=0, abs=SLOPE)


def test_the_body_origin_is_the_centre_of_volume() -> None:
    """About the origin the hull's first moment vanishes: the coupling Y_rdot = 0 and a diagonal
    M_A is the whole strip-theory matrix of the hull."""
    first = SHARP.integrate(lambda s: SHARP.stations(s) * math.pi * SHARP.radius(s) ** 2)
    assert first == pytest.approx(0.0, rel=0, abs=ROUNDING * SHARP.volume * SHARP.length)
    # the tapering tail holds less volume than the blunt nose: the centre of volume lies
    # forward of mid-length, the nose tip nearer the origin than the tail's end
    assert SHARP.stations(0.0) < SHARP.length / 2 < -SHARP.stations(SHARP.length)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"tail_length": 0.5, "tail_angle": 0.6}, "tail_angle"),  # tan > 3 D / (2 c)
        ({"tail_length": 0.5, "tail_angle": -0.1}, "tail_angle"),
        ({"nose_length": 0.2, "nose_offset": 0.2}, "nose_offset"),
        ({"tail_offset": 0.01}, "tail_offset"),  # no tail to cut
        ({"nose_length": 0.7, "tail_length": 0.6}, "nose_length"),  # no midbody
        ({"nose_shape": 0.0}, "nose_shape"),
        ({"nose_length": float("nan")}, "nose_length"),
        ({"tail_angle": "0.3"}, "tail_angle"),
    ],
)
def test_bad_profiles_name_the_field(changes: dict[str, Any], field: str) -> None:
    with pytest.raises(InputError) as err:
        VehicleParams(**changes)
    assert err.value.argument == f"VehicleParams.{field}"


def test_the_parameter_file_names_the_hull_key() -> None:
    with pytest.raises(InputError) as err:
        params_from_toml("[hull]\ntail_length = 0.5\ntail_angle = 1.0\n")
    assert err.value.argument == "[hull].tail_angle"
    with pytest.raises(InputError) as err:
        params_from_toml('[hydrodynamics]\nadded_mass = "myring"\n')
    assert err.value.argument == "[hydrodynamics].added_mass"
    assert "strip" in err.value.detail


def test_the_estimate_is_numbers_not_structure() -> None:
    """ "strip" and "spheroid" differ only in the added-mass entries of p; a file round-trips
    the word; "spheroid" is the default however written."""
    hull = VehicleParams(nose_length=0.2, tail_length=0.5, tail_angle=0.4)
    strip = hull.replace(added_mass="strip")
    spheroid = hull.replace(added_mass="spheroid")
    assert spheroid == hull and spheroid.added_mass is None
    differ = np.nonzero(strip.to_vector() != spheroid.to_vector())[0]
    layout = strip.to_vector().size
    assert layout == VehicleParams().to_vector().size
    from uv_casadi.model import parameter_layout

    entry = parameter_layout().entry("hydrodynamics.added_mass").slice
    assert set(differ) <= set(range(entry.start, entry.stop)) and differ.size == 4  # Y Z M N
    again = params_from_toml(params_to_toml(strip))
    assert again == strip and again.added_mass == "strip"
    assert VehicleParams.from_dict(strip.to_dict()) == strip
