"""The "real environment" terms: added mass, Coriolis, damping, current, thrusters."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import Trajectory, VehicleModel, VehicleParams, build_model, simulate
from uv_casadi.model.kinematics import rotation_matrices

ENERGY_DRIFT = 1e-6  # the model conserves it: RK4 at dt = 5 ms drifts by about 5e-8
ROLL_DAMPING = 1e-3  # the roll mode's damping ratio against the 0.1 it is sized for
SAME = 1e-12  # the same quantity by two constructions, to rounding
TERMINAL = 1e-9  # 40 s = many time constants: the terminal speed is reached to this
CURRENT_CLOSED_FORM = 1e-9  # RK4, dt = 0.01, on the 1/(1 + k t) relative surge speed
DRIFT_RATE = 1e-3  # the drift speed over the last 6 s of a 60 s run, m/s
FIRST_STEP = 1e-3  # w(dt) / dt against the initial sinking rate: O(dt) change of rate
LAG_CLOSED_FORM = 2e-7  # RK4 at dt / tau = 1/30 on the first-order thruster lag
ROUNDING = 1e-12
SETTLED = 1e-3  # what is left of the relative motion after 60 s (of the start)
EFFECT = 1e-6  # a term switched on changes the right-hand side by more than this
RNG = np.random.default_rng(5)
CONSERVATIVE = ["restoring", "added_mass", "coriolis"]


def random_state(scale: float = 0.5) -> np.ndarray:
    x = np.zeros(12)
    x[:3] = RNG.normal(size=3)
    x[3:6] = RNG.uniform(-0.5, 0.5, 3)
    x[6:] = RNG.normal(size=6) * scale
    return x


def energies(model: VehicleModel, traj: Trajectory) -> np.ndarray:
    """The model's energy (its Function takes the model's own state) along a trajectory."""
    return np.array([float(model.energy(model.model_state(x))) for x in traj.state])


@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
def test_energy_conserved_with_added_mass_and_coriolis(kinematics: str) -> None:
    p = VehicleParams(r_g=(0.01, 0.0, 0.005))
    model = build_model(p, terms=CONSERVATIVE, kinematics=kinematics)
    for _ in range(5):
        x0 = random_state(0.3)
        traj = simulate(model, np.zeros(4), t_final=10.0, dt=0.005, x0=x0)
        e = energies(model, traj)
        assert np.ptp(e) / abs(e[0]) < ENERGY_DRIFT


@pytest.mark.parametrize(
    "params",
    [VehicleParams(), VehicleParams(r_b=(0.0, 0.0, -0.03)), VehicleParams(r_g=(0.0, 0.0, 0.01)),
     VehicleParams(r_g=(0.02, 0.0, 0.01), r_b=(0.01, 0.0, -0.02), buoyancy=285.0)],
    ids=["paper", "cb-offset", "cg-offset", "cg-and-cb-offset"],
)  # fmt: skip
def test_roll_damping_gives_the_roll_mode_its_damping_ratio(params: VehicleParams) -> None:
    """The default roll damping is sized from the roll stiffness W z_g - B z_b and the roll
    inertia with sway free, so the linearised roll eigenpair at rest has zeta = 0.1."""
    from uv_casadi.analysis import linearize, modes
    from uv_casadi.model.hydrodynamics import ROLL_DAMPING_RATIO_DEFAULT

    roll = [
        m for m in modes(linearize(build_model(params, terms="full")))
        if m.eigenvalue.imag > 1e-9 and m.motions and m.motions[0] == "roll"
    ]  # fmt: skip
    assert len(roll) == 1
    assert roll[0].damping_ratio == pytest.approx(
        ROLL_DAMPING_RATIO_DEFAULT, rel=0, abs=ROLL_DAMPING
    )


def test_mass_matrix_is_m_rb_plus_m_a() -> None:
    p = VehicleParams()
    full = build_model(p, terms="full")
    rigid = build_model(p, terms="restoring")
    np.testing.assert_allclose(full.mass_matrix - rigid.mass_matrix,
                               np.diag(p.added_mass_diagonal), rtol=SAME, atol=SAME)  # fmt: skip
    assert np.all(np.linalg.eigvalsh(full.mass_matrix) > 0)


def test_damping_never_adds_energy() -> None:
    model = build_model(terms=["restoring", "added_mass", "coriolis", "damping"])
    for _ in range(3):
        traj = simulate(model, np.zeros(4), t_final=10.0, dt=0.01, x0=random_state(1.0))
        e = energies(model, traj)
        assert np.all(np.diff(e) <= ROUNDING * abs(e[0]))
        assert e[-1] < 0.5 * e[0]


def test_terminal_speed_of_the_surge_drag_law() -> None:
    """Balanced surge thrust F: X_u u + 1/2 rho Cd A u^2 = F at terminal speed."""
    p = VehicleParams(h_thruster=0.0, damping_linear=(3.0, 0, 0, 0.2, 0, 0))
    model = build_model(p, terms="full")
    force = 20.0
    traj = simulate(model, [force / 4] * 4, t_final=40.0, dt=0.01)
    quad = 0.5 * p.rho * p.cd_axial * np.pi * p.hull_radius**2
    lin = p.linear_damping[0]
    u_t = (-lin + np.sqrt(lin**2 + 4 * quad * force)) / (2 * quad)
    assert traj["u"][-1] == pytest.approx(u_t, rel=TERMINAL, abs=0)
    assert np.all(np.diff(traj["u"]) >= 0)  # approaches from below
    assert np.max(np.abs(traj.state[:, [1, 2, 3, 4, 5, 7, 8, 9, 10, 11]])) < ROUNDING


def test_surge_current_closed_form() -> None:
    """Heading into a 0.5 m/s current along the hull: (m + A11) u_r' = -c |u_r| u_r."""
    p = VehicleParams(current=(0.5, 0.0, 0.0))
    model = build_model(p, terms="full")
    traj = simulate(model, np.zeros(4), t_final=20.0, dt=0.01)
    c = 0.5 * p.rho * p.cd_axial * np.pi * p.hull_radius**2
    m11 = p.mass + p.added_mass_diagonal[0]
    u_r = -0.5 / (1 + c * 0.5 * traj.t / m11)
    np.testing.assert_allclose(traj["u"], 0.5 + u_r, rtol=0, atol=CURRENT_CLOSED_FORM)


def test_drift_with_a_current() -> None:
    """Zero thrust: the vehicle ends up moving with the water (current with a vertical part)."""
    current = np.array([0.3, -0.2, 0.1])
    p = VehicleParams(current=tuple(current), damping_linear=(10.0, 10.0, 10.0, 0.5, 2.0, 2.0))
    model = build_model(p, terms="full")
    x0 = np.zeros(12)
    x0[3:6] = [0.2, -0.1, 1.0]
    traj = simulate(model, np.zeros(4), t_final=60.0, dt=0.01, x0=x0)
    rot = rotation_matrices(traj.state[:, 3:6])
    v_ned = np.einsum("nij,nj->ni", rot, traj.nu[:, :3])
    rel = np.linalg.norm(v_ned - current, axis=1)
    assert rel[0] == pytest.approx(np.linalg.norm(current), rel=ROUNDING, abs=ROUNDING)
    assert rel[-1] < SETTLED * rel[0]
    assert np.all(np.diff(rel[100:]) <= ROUNDING)  # the relative speed only falls
    assert np.linalg.norm(traj.nu[-1, 3:]) < SETTLED  # and stops turning
    drift = traj.position[-1] - traj.position[-600]
    np.testing.assert_allclose(
        drift / (traj.t[-1] - traj.t[-600]), current, rtol=0, atol=DRIFT_RATE
    )


def test_terms_combine_freely() -> None:
    p = VehicleParams(buoyancy=270.0, r_g=(0.01, 0.0, 0.004), current=(0.2, 0.1, 0.0))
    only = build_model(p, terms=["restoring"])
    preset = build_model(p, terms="restoring")
    zeroed = VehicleParams(buoyancy=270.0, r_g=(0.01, 0.0, 0.004), current=(0.0, 0.0, 0.0),
                           added_mass=(0.0,) * 6, damping_linear=(0.0,) * 6, cd_axial=0.0,
                           cd_crossflow=0.0, cl_body=0.0)  # fmt: skip
    full_zero = build_model(zeroed, terms="full")
    rigid_coriolis = build_model(zeroed, terms=["restoring", "coriolis"])
    for _ in range(10):
        x, f = random_state(), RNG.normal(size=4) * 10
        np.testing.assert_allclose(
            only.rhs(only.model_state(x), f),
            preset.rhs(preset.model_state(x), f),
            rtol=SAME,
            atol=SAME,
        )
        np.testing.assert_allclose(full_zero.rhs(full_zero.model_state(x), f),
                                   rigid_coriolis.rhs(rigid_coriolis.model_state(x), f),
                                   rtol=SAME, atol=SAME)  # fmt: skip
    # and each term does change the right-hand side when its data are non-zero
    x, f = random_state(), RNG.normal(size=4)
    base = build_model(p, terms=["restoring"]).rhs(only.model_state(x), f)
    for extra in ("added_mass", "coriolis", "damping", "current"):
        if extra == "current":
            terms = ["restoring", "damping", "current"]
            ref = build_model(p, terms=["restoring", "damping"])
        else:
            terms = ["restoring", extra]
            ref = only
        got = build_model(p, terms=terms).rhs(only.model_state(x), f)
        assert np.max(np.abs(got - ref.rhs(only.model_state(x), f))) > EFFECT, extra
    del base


def test_heavy_vehicle_sinks_at_the_closed_form_rate() -> None:
    p = VehicleParams(buoyancy=270.0)
    model = build_model(p, terms="full")
    traj = simulate(model, np.zeros(4), t_final=0.02, dt=0.001)
    a0 = (p.weight - p.buoyancy_force) / (p.mass + p.added_mass_diagonal[2])
    assert traj["w"][1] / 0.001 == pytest.approx(a0, rel=FIRST_STEP, abs=0)


def test_thrust_saturation_and_lag() -> None:
    tau_lag = 0.3
    p = VehicleParams(
        thrust_min=(-5, -5, -10, -10), thrust_max=20.0, thruster_time_constant=tau_lag
    )
    model = build_model(p, terms="full")
    assert model.state_names[-4:] == ("f1_actual", "f2_actual", "f3_actual", "f4_actual")
    command = np.array([50.0, -50.0, 10.0, -50.0])
    traj = simulate(model, command, t_final=2.0, dt=0.01)
    target = np.clip(command, [-5, -5, -10, -10], 20.0)
    closed = target[None, :] * (1 - np.exp(-traj.t[:, None] / tau_lag))
    actual = np.column_stack([traj[f"f{i}_actual"] for i in range(1, 5)])
    np.testing.assert_allclose(actual, closed, rtol=0, atol=LAG_CLOSED_FORM)
    np.testing.assert_array_equal(traj.thrust[0], command)  # f1..f4 stay the commanded ones
    sat_only = build_model(VehicleParams(thrust_max=20.0), terms="ideal")
    traj = simulate(sat_only, [30, 30, 30, 30], t_final=1.0)
    assert traj["u"][-1] == pytest.approx(80 / 28.6, rel=ROUNDING, abs=ROUNDING)
    np.testing.assert_array_equal(traj["f1_actual"], 20.0)


def test_full_paper_cases_stay_finite_and_slow() -> None:
    """With drag the paper's thrusts give a couple of m/s, not the drag-free tens."""
    model = build_model(terms="full")
    for thrust in ([14, 14, 22, 22], [14, 21, 33, 22], [20, 20, 10, 10]):
        traj = simulate(model, thrust, t_final=20.0)
        speed = np.linalg.norm(traj.nu[:, :3], axis=1)
        assert np.all(np.isfinite(traj.state)) and speed.max() < 5.0
