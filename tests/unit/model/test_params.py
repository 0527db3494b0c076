"""VehicleParams and the thrust matrix (eq. 15, docs/theory.md, corrections 7-8)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from uv_casadi import InputError, ThrusterLayout, VehicleParams

EXACT = 1e-15  # entries built from the paper's numbers, to rounding
MOMENT = 1e-14  # a cross product of random vectors, to rounding
PAPER_ROUNDING = 1e-4  # the paper prints W h = 4.21 N m to three figures
INERTIA_ROUNDING = 2e-3  # the paper's inertias, printed to three or four figures


def test_defaults_are_the_papers_numbers(params: VehicleParams) -> None:
    assert (params.mass, params.Ixx, params.Iyy, params.Izz) == (28.6, 0.143, 3.504, 3.504)
    assert (params.length, params.d, params.h_cb, params.h_thruster) == (1.2, 0.09, 0.015, 0.015)
    assert (params.r1, params.r2, params.g) == (0.06, 0.06, 9.81)
    assert (
        params.buoyancy_force == params.weight == pytest.approx(28.6 * 9.81, rel=EXACT, abs=EXACT)
    )
    assert params.center_of_buoyancy == (0.0, 0.0, -0.015)
    # docs/theory.md, correction 5: W h = 4.21 N m
    assert params.weight * params.h_cb == pytest.approx(4.2085, rel=0, abs=PAPER_ROUNDING)


def test_inertias_are_a_solid_cylinder_of_radius_0p1(params: VehicleParams) -> None:
    """docs/theory.md, correction 7: the stated inertias match r = 100 mm, l = 1.2 m."""
    r, m, length = params.hull_radius, params.mass, params.length
    assert 0.5 * m * r**2 == pytest.approx(params.Ixx, rel=INERTIA_ROUNDING, abs=0)
    assert m * (3 * r**2 + length**2) / 12 == pytest.approx(params.Iyy, rel=INERTIA_ROUNDING, abs=0)


def test_thrust_matrix_equals_eq15_entry_by_entry(params: VehicleParams) -> None:
    d, h = params.d, params.h_thruster
    eq15 = np.array(
        [
            [1, 1, 1, 1],
            [0, 0, 0, 0],
            [0, 0, 0, 0],
            [0, 0, 0, 0],
            [-d - h / 2, -d - h / 2, +d - h / 2, +d - h / 2],
            [+d, -d, -d, +d],
        ]
    )
    t_matrix = params.thrust_matrix()
    assert t_matrix.shape == (6, 4)
    for i in range(6):
        for j in range(4):
            assert t_matrix[i, j] == pytest.approx(eq15[i, j], rel=0, abs=EXACT), (i, j)


def test_layout_columns_are_force_and_moment() -> None:
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(3, 3))
    dirs = rng.normal(size=(3, 3))
    layout = ThrusterLayout(positions=tuple(map(tuple, pos)), directions=tuple(map(tuple, dirs)))
    t_matrix = layout.matrix()
    for i in range(3):
        e = dirs[i] / np.linalg.norm(dirs[i])
        np.testing.assert_allclose(t_matrix[:3, i], e, rtol=0, atol=EXACT)
        # moment of f e at r about the origin, component by component
        r = pos[i]
        moment = [r[1] * e[2] - r[2] * e[1], r[2] * e[0] - r[0] * e[2], r[0] * e[1] - r[1] * e[0]]
        np.testing.assert_allclose(t_matrix[3:, i], moment, rtol=MOMENT, atol=EXACT)


def test_second_vehicle_is_new_data() -> None:
    p = VehicleParams(d=0.12, h_thruster=0.0)
    t_matrix = p.thrust_matrix()
    np.testing.assert_allclose(t_matrix[4], [-0.12, -0.12, 0.12, 0.12], rtol=0, atol=EXACT)
    assert p.replace(mass=30.0).mass == 30.0


@pytest.mark.parametrize(
    ("field", "value"),
    [("mass", -1.0), ("mass", 0.0), ("Ixx", math.nan), ("Iyy", math.inf), ("rho", -5.0),
     ("d", -0.1), ("g", "9.81"), ("length", 0.0), ("buoyancy", -1.0), ("buoyancy", math.nan)],
)  # fmt: skip
def test_bad_values_name_the_field(field: str, value: Any) -> None:
    with pytest.raises(InputError, match=rf"VehicleParams\.{field}") as info:
        VehicleParams(**{field: value})
    assert info.value.argument == f"VehicleParams.{field}"


def test_non_physical_inertia_is_refused() -> None:
    with pytest.raises(InputError, match="Izz"):
        VehicleParams(Ixx=0.1, Iyy=0.1, Izz=1.0)


def test_bad_layout() -> None:
    with pytest.raises(InputError, match=r"directions\[0\]"):
        ThrusterLayout(positions=((0, 0, 0),), directions=((0, 0, 0),))
    with pytest.raises(InputError, match="one entry per position"):
        ThrusterLayout(positions=((0, 0, 0), (1, 0, 0)), directions=((1, 0, 0),))
    with pytest.raises(InputError, match="r_g"):
        VehicleParams(r_g=(0.0, 1.0))  # type: ignore[arg-type]  # two values, on purpose


def test_dict_round_trip_and_unknown_key(params: VehicleParams) -> None:
    again = VehicleParams.from_dict(params.to_dict())
    assert again == params
    custom = VehicleParams(thrusters=params.thruster_layout, buoyancy=270.0, r_b=(0, 0, -0.02))
    assert VehicleParams.from_dict(custom.to_dict()) == custom
    with pytest.raises(InputError, match="'masss'"):
        VehicleParams.from_dict({"masss": 1.0})


def test_a_hull_must_be_slender() -> None:
    """Issue 13: length 0.2 with the default radius once failed later, in every command,
    with a 'prolate spheroid' traceback."""
    with pytest.raises(InputError) as info:
        VehicleParams(length=0.2)
    assert (
        info.value.argument == "VehicleParams.hull_radius"
        and "half the length" in info.value.detail
    )
    with pytest.raises(InputError, match="strip_points"):
        VehicleParams(strip_points=100_000)
