"""Exact linearisation, modes, controllability and observability."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.analysis import (
    controllability,
    linearize,
    modes,
    observability,
    oscillation,
    trim_cruise,
)

FD_REL = 1e-6  # central differences against the exact Jacobians
FD_STEP = 1e-6
FREQUENCY = 1e-12  # natural frequencies and damping against their closed forms
ROLL_DAMPING = 1e-9  # the default roll damping ratio, 0.1
UNSTABLE = 1e-9  # a growth rate (1/s) above rounding
RATE_SCALING = 1e-4  # the yaw divergence doubles with speed (|u| smoothed over 1 cm/s)
RNG = np.random.default_rng(2)


def central_differences(
    model: VehicleModel, x: np.ndarray, f: np.ndarray, h: float = FD_STEP
) -> tuple[np.ndarray, np.ndarray]:
    """d rhs / d x and d rhs / d f of an Euler model (its state is the 12-vector)."""
    a = np.column_stack(
        [(model.rhs(x + h * e, f) - model.rhs(x - h * e, f)) / (2 * h) for e in np.eye(x.size)]
    )
    b = np.column_stack(
        [(model.rhs(x, f + h * e) - model.rhs(x, f - h * e)) / (2 * h) for e in np.eye(f.size)]
    )
    return a, b


@pytest.mark.parametrize("preset", ["ideal", "restoring", "full"])
def test_jacobians_equal_central_differences(preset: str) -> None:
    p = VehicleParams(current=(0.2, -0.1, 0.05), r_g=(0.01, 0, 0.003))
    euler = build_model(p, terms=preset, kinematics="euler")
    quat = build_model(p, terms=preset)
    for _ in range(3):
        x = np.concatenate([RNG.normal(size=3), RNG.uniform(-0.6, 0.6, 3), RNG.normal(size=6)])
        f = RNG.normal(size=4) * 10
        sys = linearize(quat, x, f)  # reduced through the Euler twin
        a_fd, b_fd = central_differences(euler, x, f)
        scale_a = max(1.0, np.abs(a_fd).max())
        np.testing.assert_allclose(sys.A, a_fd, rtol=FD_REL, atol=FD_REL * scale_a)
        np.testing.assert_allclose(sys.B, b_fd, rtol=FD_REL, atol=FD_REL)


def test_named_signals() -> None:
    sys = linearize(build_model(terms="restoring"))
    assert list(sys.state_labels) == ["x", "y", "z", "phi", "theta", "psi",
                                      "u", "v", "w", "p", "q", "r"]  # fmt: skip
    assert list(sys.input_labels) == ["f1", "f2", "f3", "f4"]
    lag = linearize(build_model(VehicleParams(thruster_time_constant=0.1), terms="full"))
    assert lag.nstates == 16 and str(lag.state_labels[-1]) == "f4_actual"


def test_roll_and_pitch_frequencies_at_rest(params: VehicleParams) -> None:
    sys = linearize(build_model(params, terms="restoring"))
    wh = params.weight * params.h_cb
    wn, zeta = oscillation(sys, "roll")
    assert wn == pytest.approx(np.sqrt(wh / params.Ixx), rel=FREQUENCY, abs=0)
    assert abs(zeta) < FREQUENCY
    wn, zeta = oscillation(sys, "pitch")
    assert wn == pytest.approx(np.sqrt(wh / params.Iyy), rel=FREQUENCY, abs=0)
    assert abs(zeta) < FREQUENCY
    wn, zeta = oscillation(linearize(build_model(params, terms="full")), "roll")
    assert zeta == pytest.approx(0.1, rel=ROLL_DAMPING, abs=0)  # the default roll damping


def test_controllability_ranks() -> None:
    """Rest: the thrusts reach surge, pitch and yaw only (rank 6, every preset).
    Cruise: speed couples depth to pitch (z' = w - U theta) and lateral position to yaw
    (y' = v + U psi): rank 8 in the drag-free presets, whose v, w, phi, p stay out.
    In the full model the Coriolis terms couple sway to yaw rate and heave to pitch rate
    and the hull's body lift damps v and w: rank 10, only roll is left."""
    expected_cruise = {"ideal": 8, "restoring": 8, "full": 10}
    for preset, rank in expected_cruise.items():
        model = build_model(terms=preset)
        rest = controllability(linearize(model))
        assert rest.rank == 6, preset
        assert rest.missing_motions == ("sway", "heave", "roll")
        trim = trim_cruise(model, 1.0)
        cruise = controllability(linearize(model, trim.state, trim.thrust))
        assert cruise.rank == rank, preset
        if preset == "full":
            assert cruise.missing_motions == ("roll",)
        else:
            assert set(cruise.missing_states) == {"phi", "p", "v", "w"}
    # without the body lift, the Coriolis coupling alone leaves v + k U psi and
    # w - k U theta invariant (no linear sway or heave force): rank 8 again
    no_lift = build_model(VehicleParams(cl_body=0.0), terms="full")
    trim = trim_cruise(no_lift, 1.0)
    assert controllability(linearize(no_lift, trim.state, trim.thrust)).rank == 8


def test_munk_moment_makes_cruise_unstable() -> None:
    model = build_model(terms="full")
    trim = trim_cruise(model, 1.0)
    found = modes(linearize(model, trim.state, trim.thrust))
    unstable = [m for m in found if m.eigenvalue.real > UNSTABLE]
    assert {m.motions[0] for m in unstable} == {"heave", "yaw"}  # heave-pitch, yaw-sway
    assert {"pitch"} <= {mo for m in unstable for mo in m.motions}
    # the yaw divergence grows with speed (the Munk moment is (A22 - A11) u v)
    fast = trim_cruise(model, 2.0)
    rates = [max(m.eigenvalue.real for m in modes(linearize(model, t.state, t.thrust)))
             for t in (trim, fast)]  # fmt: skip
    assert rates[1] == pytest.approx(2 * rates[0], rel=RATE_SCALING, abs=0)


def test_observability() -> None:
    sys = linearize(build_model(terms="full"))
    rep = observability(sys, ["z", "phi", "theta", "psi", "u", "v", "w"])
    assert rep.rank == 10 and set(rep.missing_states) == {"x", "y"}
    rep = observability(sys, ["x", "y", "z", "phi", "theta", "psi"])
    assert rep.full
    with pytest.raises(InputError, match="sensors"):
        observability(sys, ["depth"])


def test_bad_operating_points() -> None:
    model = build_model()
    with pytest.raises(InputError, match="state"):
        linearize(model, np.zeros(5))
    with pytest.raises(InputError, match="thrust"):
        linearize(model, None, [1, 2])
    x = np.zeros(12)
    x[4] = np.pi / 2
    with pytest.raises(InputError, match="singularity"):
        linearize(model, x)
