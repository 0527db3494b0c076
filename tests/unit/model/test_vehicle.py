"""The symbolic model: restoring forces, mass matrix, energy, named Functions."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.model import resolve_terms

TIGHT = 1e-12  # two evaluations of the same closed form, to rounding
POWER = 1e-10  # a gradient of the energy dotted with the right-hand side
RNG = np.random.default_rng(3)


def errata_g(p: VehicleParams, phi: float, theta: float) -> np.ndarray:
    """docs/theory.md, correction 4, Fossen's g(eta) written out term by term."""
    w, b = p.weight, p.buoyancy_force
    xg, yg, zg = p.r_g
    xb, yb, zb = p.center_of_buoyancy
    c, s = np.cos, np.sin
    return np.array(
        [
            (w - b) * s(theta),
            -(w - b) * c(theta) * s(phi),
            -(w - b) * c(theta) * c(phi),
            -(yg * w - yb * b) * c(theta) * c(phi) + (zg * w - zb * b) * c(theta) * s(phi),
            (zg * w - zb * b) * s(theta) + (xg * w - xb * b) * c(theta) * c(phi),
            -(xg * w - xb * b) * c(theta) * s(phi) - (yg * w - yb * b) * s(theta),
        ]
    )


def state_at(model: VehicleModel, euler_state: np.ndarray) -> np.ndarray:
    return model.model_state(euler_state)


@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
def test_restoring_force_matches_errata_formula(kinematics: str) -> None:
    p = VehicleParams(buoyancy=270.0, r_g=(0.01, -0.02, 0.005), r_b=(-0.03, 0.01, -0.02))
    model = build_model(p, terms="restoring", kinematics=kinematics)
    for _ in range(10):
        x = np.concatenate([RNG.normal(size=3), RNG.uniform(-1.4, 1.4, 3), RNG.normal(size=6)])
        g = np.asarray(model.restoring_force(state_at(model, x))).ravel()
        np.testing.assert_allclose(g, errata_g(p, x[3], x[4]), rtol=TIGHT, atol=TIGHT)


def test_eq11_neutral_vehicle(
    models: dict[tuple[str, str], VehicleModel], params: VehicleParams
) -> None:
    """docs/theory.md, correction 5: g = [0, 0, 0, W h c(theta) s(phi), W h s(theta), 0]."""
    model = models[("restoring", "euler")]
    wh = params.weight * params.h_cb
    phi, theta = 0.2, -0.3
    x = np.zeros(12)
    x[3:5] = phi, theta
    g = np.asarray(model.restoring_force(x)).ravel()
    expected = [0, 0, 0, wh * np.cos(theta) * np.sin(phi), wh * np.sin(theta), 0]
    np.testing.assert_allclose(g, expected, rtol=TIGHT, atol=TIGHT)
    nu_dot = model.rhs(x, np.zeros(4))[6:]
    assert nu_dot[3] < 0 and nu_dot[4] > 0  # opposes a positive roll and a negative pitch


def test_ideal_model_is_eq18(
    models: dict[tuple[str, str], VehicleModel], params: VehicleParams
) -> None:
    model = models[("ideal", "euler")]
    f = np.array([14.0, 21.0, 33.0, 22.0])
    x = np.concatenate([[1, 2, 3, 0.4, 0.5, 0.6], RNG.normal(size=6)])
    nu_dot = model.rhs(x, f)[6:]
    masses = np.array([params.mass] * 3 + [params.Ixx, params.Iyy, params.Izz])
    np.testing.assert_allclose(nu_dot, params.thrust_matrix() @ f / masses, rtol=TIGHT, atol=TIGHT)
    np.testing.assert_allclose(model.mass_matrix, np.diag(masses), rtol=TIGHT, atol=TIGHT)


def test_mass_matrix_with_cg_offset_is_spd() -> None:
    model = build_model(VehicleParams(r_g=(0.05, 0.0, 0.02)))
    m = model.mass_matrix
    np.testing.assert_allclose(m, m.T, rtol=TIGHT, atol=TIGHT)
    assert np.all(np.linalg.eigvalsh(m) > 0)


@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
def test_power_balance(kinematics: str) -> None:
    """dE/dt = nu^T T f exactly: g(eta) is the gradient of the potential."""
    p = VehicleParams(buoyancy=275.0, r_g=(0.01, 0.0, 0.004))
    model = build_model(p, terms="restoring", kinematics=kinematics)
    xs = ca.SX.sym("x", model.n_states)
    grad = ca.Function("grad", [xs], [ca.gradient(model.energy(xs), xs)])
    for _ in range(5):
        x = state_at(model, np.concatenate([RNG.normal(size=3), RNG.uniform(-1, 1, 3),
                                            RNG.normal(size=6)]))  # fmt: skip
        f = RNG.normal(size=4) * 10
        power = float(np.asarray(grad(x)).ravel() @ model.rhs(x, f))
        expected = float(x[-6:] @ p.thrust_matrix() @ f)
        assert power == pytest.approx(expected, rel=POWER, abs=POWER)


def test_euler_and_quaternion_right_hand_sides_agree(
    models: dict[tuple[str, str], VehicleModel],
) -> None:
    for preset in ("ideal", "restoring"):
        me, mq = models[(preset, "euler")], models[(preset, "quaternion")]
        x = np.concatenate([RNG.normal(size=3), [0.3, -0.4, 2.0], RNG.normal(size=6)])
        f = np.array([10.0, -5.0, 7.0, 3.0])
        de, dq = me.rhs(x, f), mq.rhs(mq.model_state(x), f)
        np.testing.assert_allclose(dq[:3], de[:3], rtol=TIGHT, atol=TIGHT)  # position rates
        np.testing.assert_allclose(dq[7:], de[6:], rtol=TIGHT, atol=TIGHT)  # nu_dot


def test_functions_are_named(models: dict[tuple[str, str], VehicleModel]) -> None:
    model = models[("restoring", "quaternion")]
    assert model.dynamics.name() == "dynamics"
    assert model.dynamics.name_in() == ["state", "thrust"]
    assert model.dynamics.name_out() == ["state_dot"]
    assert model.thrust_map.name_out() == ["tau"]
    for fn in (model.dynamics, model.thrust_map, model.restoring_force, model.energy,
               model.to_euler_state, model.from_euler_state, model.project_state):  # fmt: skip
        assert not fn.has_free()
    assert model.n_states == 13 and model.n_thrusters == 4
    assert model.name == "restoring/quaternion"


def test_terms_select_by_name() -> None:
    assert resolve_terms("ideal") == ("ideal", ())
    assert resolve_terms(["restoring"]) == ("restoring", ("restoring",))
    assert resolve_terms([]) == ("ideal", ())
    assert resolve_terms("full")[1] == ("restoring", "added_mass", "coriolis", "damping", "current")
    with pytest.raises(InputError, match="'sporty'"):
        build_model(terms="sporty")
    with pytest.raises(InputError, match="'drag'"):
        build_model(terms=["restoring", "drag"])
    with pytest.raises(InputError, match="kinematics"):
        build_model(kinematics="rodrigues")
    with pytest.raises(InputError, match="VehicleParams"):
        build_model(params={"mass": 1.0})  # type: ignore[arg-type]


@pytest.mark.parametrize("terms", [None, 3, {"restoring": 1}.keys()])
def test_terms_of_the_wrong_type_are_named(terms: object) -> None:
    with pytest.raises(InputError) as info:
        build_model(terms=terms)  # type: ignore[arg-type]
    assert info.value.argument == "terms"
