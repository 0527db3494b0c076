"""The multiple-shooting NLP: its layout, its bounds, its constraints at a known point."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import VehicleModel, VehicleParams, build_model
from uv_casadi.ocp import PITCH_LIMIT, Layout, PlanOptions, PlanProblem, Transcription

from .ocp_checks import D


def test_the_layout_packs_stage_by_stage() -> None:
    fixed, free = Layout(3, 4, False, 6.0), Layout(3, 4, True, 6.0)
    assert (fixed.n_w, free.n_w, fixed.stage_length) == (16 * 3 + 12, 16 * 3 + 13, 16)
    X, U = np.arange(48.0).reshape(4, 12), -np.arange(12.0).reshape(3, 4)
    w = free.pack(X, U, 7.5)
    np.testing.assert_array_equal(w[:16], np.r_[X[0], U[0]])  # [x0, u0, x1, u1, ...]
    back = free.unpack(w)
    np.testing.assert_array_equal(back[0], X)
    np.testing.assert_array_equal(back[1], U)
    assert back[2] == 7.5 and fixed.unpack(fixed.pack(X, U, 0.0))[2] == 6.0  # fixed: t_final
    np.testing.assert_array_equal(free.stage_of_variable, np.minimum(np.arange(61) // 16, 3))


@pytest.fixture(scope="module")
def transcription(restoring: VehicleModel) -> Transcription:
    options = PlanOptions(intervals=10, t_final=5.0, substeps=1, depth_window=(-1.0, 2.0),
                          obstacles=1, waypoints=(0.5,), target_tolerance=(0.1, D(2)),
                          rate_max=3.0)  # fmt: skip
    return Transcription(PlanProblem(restoring, options))


def test_the_bounds(transcription: Transcription) -> None:
    layout = transcription.layout
    lo, hi = (layout.unpack(np.array(b)) for b in (transcription.lbx, transcription.ubx))
    np.testing.assert_array_equal(lo[0][:, 4], -PITCH_LIMIT)
    np.testing.assert_array_equal(hi[0][:, 4], PITCH_LIMIT)
    np.testing.assert_array_equal(lo[0][:, 2], -1.0)  # the depth window on every grid point
    np.testing.assert_array_equal(hi[0][:, 2], 2.0)
    assert np.all(np.isinf(lo[0][:, [0, 1, 3, 5, 6]]))
    np.testing.assert_array_equal(lo[1], -40.0)
    np.testing.assert_array_equal(hi[1], 40.0)
    for bound in (transcription.lbx, transcription.ubx, transcription.lbg, transcription.ubg):
        assert not bound.flags.writeable
    assert transcription.n_w == layout.n_w == 16 * 10 + 12
    assert transcription.expand  # small: evaluated as one SX graph


def test_the_vehicles_limits_are_the_thrust_bounds() -> None:
    model = build_model(VehicleParams(thrust_min=-3.5, thrust_max=(3.5, 3.5, 2.0, 2.0)),
                        terms="ideal")  # fmt: skip
    tr = Transcription(PlanProblem(model, PlanOptions(intervals=4, t_final=2.0, substeps=1)))
    _, lo, _ = tr.layout.unpack(np.array(tr.lbx))
    _, hi, _ = tr.layout.unpack(np.array(tr.ubx))
    np.testing.assert_array_equal(lo, np.full((4, 4), -3.5))
    np.testing.assert_array_equal(hi, np.tile([3.5, 3.5, 2.0, 2.0], (4, 1)))


def test_the_constraints_at_a_known_point(
    transcription: Transcription, restoring: VehicleModel
) -> None:
    """Rest at the origin throughout: no shooting gap, the start holds, the waypoint and
    target rows are the offsets, the obstacle rows the squared clearances, no rate."""
    nlp = transcription.nlp
    assert nlp["x"].size1() == transcription.n_w and nlp["p"].size1() == transcription.n_p
    assert transcription.n_request == 12 + 6 + 4 + 3  # then the vehicle's numbers
    assert transcription.n_p == transcription.n_request + restoring.p.size
    assert transcription.vehicle_slice == slice(25, transcription.n_p)
    w = np.zeros(transcription.n_w)
    target, obstacle, waypoint = [1, 2, 3, 0, 0, 0.5], [3, 0, 0, 1], [0.5, 0.5, 0]
    params = np.r_[np.zeros(12), target, obstacle, waypoint, restoring.p]
    g = transcription.constraints(w, params)
    assert g.shape == (transcription.n_g,) and transcription.equality.shape == g.shape
    hull = 0.1 + 0.2
    clearance = 3.0**2 - (1 + hull) ** 2
    values, counts = np.unique(np.round(g[g != 0], 12), return_counts=True)
    expected = {
        -3.0: 1, -2.0: 1, -1.0: 1,  # the end position's offset
        -1.5: 4 * 9, 1.5: 4 * 9,  # |df| <= 3 N/s * 0.5 s, both sides, for 9 steps
        -0.5: 3,  # the end yaw and the waypoint's x and y
        round(clearance, 12): 11,  # the obstacle, at each grid point
    }  # fmt: skip
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == expected
    assert transcription.max_violation(w, g) == pytest.approx(3.0 - 0.1)  # the end offset
    eq = transcription.equality
    assert np.sum(eq) == 12 * 10 + 12 + 3 + 6  # gaps, start, waypoint, end velocity
    # the hull radius is the vehicle's, from p: 0.3 m of hull keeps 0.2 m more clear
    wider = params.copy()
    wider[25 + restoring.parametric.layout.index("geometry.hull_radius")] = 0.3
    g_wider = transcription.constraints(w, wider)
    narrower = 3.0**2 - (1 + 0.3 + 0.2) ** 2
    assert np.sum(np.isclose(g_wider, narrower, rtol=0, atol=1e-12)) == 11
    np.testing.assert_array_equal(np.isclose(g_wider, g, rtol=0, atol=0), g != clearance)


def test_the_thrust_bounds_are_set_per_vehicle(
    transcription: Transcription, restoring: VehicleModel
) -> None:
    """The NLP's thrust bounds are the variables' bounds of a solve: one transcription gives
    any vehicle's, the states' bounds unchanged."""
    lbx, ubx = transcription.variable_bounds(np.full(4, -3.5), np.array([3.5, 3.5, 2.0, 2.0]))
    layout = transcription.layout
    (x_lo, u_lo, _), (x_hi, u_hi, _) = layout.unpack(np.array(lbx)), layout.unpack(np.array(ubx))
    np.testing.assert_array_equal(x_hi[:, 4], PITCH_LIMIT)
    np.testing.assert_array_equal(u_lo, -3.5)
    np.testing.assert_array_equal(u_hi, np.tile([3.5, 3.5, 2.0, 2.0], (10, 1)))
    own_lo, _, _ = layout.unpack(np.array(transcription.lbx))
    np.testing.assert_array_equal(x_lo, own_lo)  # pitch and depth as before
    assert not lbx.flags.writeable and not ubx.flags.writeable
    w = layout.pack(np.zeros((11, 12)), np.full((10, 4), 3.0), 5.0)
    g = transcription.constraints(w, np.r_[np.zeros(transcription.n_request), restoring.p])
    assert transcription.max_violation(w, g, lbx, ubx) >= 1.0  # 3 N above the 2 N bound
    assert transcription.max_violation(w, g) < 1.0  # within the planner's own 40 N
