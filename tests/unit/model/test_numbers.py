"""The derived numbers of a vehicle: what the right-hand side computes from p alone."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import VehicleParams, build_model
from uv_casadi.model.hydrodynamics import hull_strips

SAME = 1e-12


def test_derived_numbers_are_their_closed_forms() -> None:
    params = VehicleParams(cd_axial=0.33, rho=1020.0, buoyancy=283.0)
    model = build_model(params, terms="full")
    d = model.derived_numbers
    m_total = np.array([params.mass] * 3 + [params.Ixx, params.Iyy, params.Izz])
    m_total = m_total + params.added_mass_diagonal
    np.testing.assert_allclose(np.diag(np.array(d.mass_inv)), 1 / m_total, rtol=SAME, atol=0)
    np.testing.assert_allclose(np.array(d.thrust_matrix), params.thrust_matrix(), rtol=SAME,
                               atol=SAME)  # fmt: skip
    xs, ws = hull_strips(params.length, params.strip_points)
    np.testing.assert_allclose(np.array(d.strip_x).ravel(), xs, rtol=SAME, atol=SAME)
    coef = 0.5 * params.rho * params.cd_crossflow * 2 * params.hull_radius
    np.testing.assert_allclose(np.array(d.strip_c).ravel(), coef * ws, rtol=SAME, atol=0)
    assert float(d.axial) == pytest.approx(params.axial_drag_coefficient, rel=SAME, abs=0)
    assert float(d.net_weight) == pytest.approx(params.weight - 283.0, rel=SAME, abs=0)
    arm = params.weight * np.array(params.r_g) - 283.0 * np.array(params.center_of_buoyancy)
    np.testing.assert_allclose(np.array(d.arm).ravel(), arm, rtol=SAME, atol=SAME)


def test_a_centre_of_gravity_off_the_origin_gives_a_full_mass_matrix() -> None:
    diagonal = build_model(VehicleParams(), terms="full")
    full = build_model(VehicleParams(r_g=(0.01, 0.0, 0.02)), terms="full")
    assert diagonal.structure.cg_at_origin and not full.structure.cg_at_origin
    inv = np.array(full.derived_numbers.mass_inv)
    np.testing.assert_allclose(inv @ full.mass_matrix, np.eye(6), rtol=0, atol=SAME)
    assert np.count_nonzero(np.array(diagonal.derived_numbers.mass_inv)) == 6
    # only the structural non-zeros are entries of the numbers vector
    assert diagonal.numbers.size < full.numbers.size
