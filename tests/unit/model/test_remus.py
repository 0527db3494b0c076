"""The REMUS 100 shipped with the package: Prestero's hull coefficients and Fossen's PVS surge.

``remus100`` is the hull of Prestero (2001): his values for the hull are
X_udot = -0.93 kg and the body-lift moment M_uwl = -4.47 kg; strip theory over
its Myring profile gives Y_vdot = -32.6 kg and M_qdot = -3.55 kg m^2 (hull only,
no fins).  ``remus100_pvs`` is the vehicle as the Python Vehicle Simulator sets
it up (a spheroid of 1.6 m by 0.19 m): under 20 N its surge speed is 0.6036 m/s
after 1 s and 1.8094 m/s at the end.
"""

from __future__ import annotations

import math
from importlib import resources

import casadi as ca
import numpy as np
import pytest

from uv_casadi import InputError, VehicleParams, build_model, simulate
from uv_casadi.model import damping_vector, load_params
from uv_casadi.model.paramfile import SHIPPED, shipped_params

PRESTERO = 0.05  # X_udot and M_uw against Prestero's values for the hull
STRIP = 0.10  # Y_vdot and M_qdot against strip theory on his profile
PVS = 1e-3  # surge speeds against PVS's (m/s)
CLOSED_FORM = 1e-6  # RK4 at 10 ms against the tanh of the surge equation (m/s)
LIFT_SMOOTHING = 1e-4  # |u| smoothed over 1 cm/s in the body lift, at u = 1 m/s


@pytest.fixture(scope="module")
def remus() -> VehicleParams:
    return load_params("remus100")


@pytest.fixture(scope="module")
def pvs() -> VehicleParams:
    return load_params("remus100_pvs")


def test_the_shipped_files_load_by_name() -> None:
    for name in SHIPPED:
        assert resources.files("uv_casadi").joinpath("data", f"{name}.toml").is_file()
        assert load_params(name) == shipped_params(name)
    with pytest.raises(InputError) as err:
        shipped_params("remus600")
    assert err.value.argument == "name" and "remus100" in err.value.detail
    with pytest.raises(InputError) as err:
        load_params("remus600")
    assert err.value.argument == "path" and "remus100_pvs" in err.value.detail


def test_remus_100_added_mass(remus: VehicleParams) -> None:
    """-X_udot from the spheroid of the hull's length and diameter, the transverse terms by
    strip theory over the Myring profile, about its centre of volume (the origin)."""
    x_udot, y_vdot, z_wdot, k_pdot, m_qdot, n_rdot = -remus.added_mass_diagonal
    assert x_udot == pytest.approx(-0.93, rel=PRESTERO, abs=0)
    assert y_vdot == pytest.approx(-32.6, rel=STRIP, abs=0) and z_wdot == y_vdot
    assert m_qdot == pytest.approx(-3.55, rel=STRIP, abs=0) and n_rdot == m_qdot
    assert k_pdot == 0.0
    # the spheroid of the same length and diameter is low: about 75 % and 54 % of these
    spheroid = remus.replace(added_mass="spheroid").added_mass_diagonal
    assert spheroid[0] == remus.added_mass_diagonal[0]
    assert 0.7 < spheroid[1] / -y_vdot < 0.8 and 0.5 < spheroid[4] / -m_qdot < 0.6


def test_remus_100_body_lift_moment(remus: VehicleParams) -> None:
    """M_uw = d^2 M / du dw of the hull's damping at u = 1 m/s: -4.47 kg (Prestero's M_uwl);
    the cross-flow drag adds nothing to it (the strips are placed symmetrically)."""
    nu = ca.SX.sym("nu", 6)
    pitch = -damping_vector(remus, nu)[4]  # the moment on the hull
    mixed = ca.Function("m_uw", [nu], [ca.jacobian(ca.jacobian(pitch, nu)[2], nu)[0]])
    m_uw = float(mixed([1.0, 0, 0, 0, 0, 0]))
    assert m_uw == pytest.approx(-4.47, rel=PRESTERO, abs=0)
    lift = 0.5 * remus.rho * (2 * remus.hull_radius) ** 2 * remus.cl_body
    assert m_uw == pytest.approx(lift * remus.body_lift_position, rel=LIFT_SMOOTHING, abs=0)


def _surge_closed_form(p: VehicleParams, thrust: float, t: float) -> float:
    """u(t) = U tanh(t sqrt(c F) / (m - X_udot)) from rest, U = sqrt(F / c)."""
    c = p.axial_drag_coefficient
    return math.sqrt(thrust / c) * math.tanh(
        t * math.sqrt(c * thrust) / (p.mass + p.added_mass_diagonal[0])
    )


def test_pvs_surge_closed_form(pvs: VehicleParams) -> None:
    """The surge equation of PVS's REMUS 100 under 20 N: 0.6036 m/s at 1 s, 1.8094 terminal;
    a simulation with the CG on the thrust line (surge alone moves) is the closed form."""
    assert pvs.mass + pvs.added_mass_diagonal[0] == pytest.approx(31.03 + 0.839, abs=1e-3)
    assert _surge_closed_form(pvs, 20.0, 1.0) == pytest.approx(0.6036, rel=0, abs=PVS)
    assert math.sqrt(20.0 / pvs.axial_drag_coefficient) == pytest.approx(1.8094, rel=0, abs=PVS)
    level = build_model(pvs.replace(r_g=(0.0, 0.0, 0.0)), terms="full")
    run = simulate(level, [20.0], t_final=1.0, dt=0.01)
    closed = _surge_closed_form(pvs, 20.0, 1.0)
    assert run.state[-1, 6] == pytest.approx(closed, rel=0, abs=CLOSED_FORM)
    np.testing.assert_allclose(run.state[-1, [7, 8, 9, 10, 11]], 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "terms", [("added_mass", "damping"), ("restoring", "added_mass", "damping")],
    ids=lambda t: "+".join(t),
)  # fmt: skip
def test_pvs_surge_speeds(pvs: VehicleParams, terms: tuple[str, ...]) -> None:
    """PVS's vehicle itself (its CG 2 cm below the thrust line: surging pitches it a little):
    0.6036 m/s after 1 s and 1.8094 m/s after 60 s under 20 N, within 1e-3."""
    model = build_model(pvs, terms=list(terms))
    run = simulate(model, [20.0], t_final=60.0, dt=0.01)
    assert run.t[100] == pytest.approx(1.0, rel=0, abs=1e-12)
    assert run.state[100, 6] == pytest.approx(0.6036, rel=0, abs=PVS)
    assert run.state[-1, 6] == pytest.approx(1.8094, rel=0, abs=PVS)
    pitch = np.abs(run.state[:, 4]).max()
    # it pitches: a little against the restoring moment, freely without it (no moment acts
    # once the speed is steady, so the surge speed is the same)
    assert 0.01 < pitch < 0.2 if "restoring" in terms else pitch > 0.2


def test_the_finless_hull_is_unstable_in_pitch(pvs: VehicleParams) -> None:
    """With the Coriolis term (and so the Munk moment -(Z_wdot - X_udot) u w) the finless hull
    does not keep its pitch at speed: it turns over, which PVS's fins prevent."""
    a = pvs.added_mass_diagonal
    # per unit sin(theta) at 1.8 m/s: the Munk moment's slope against the restoring moment's
    assert (a[2] - a[0]) * 1.8**2 > 10 * pvs.weight * pvs.r_g[2]
    run = simulate(build_model(pvs, terms="full"), [20.0], t_final=40.0, dt=0.01)
    assert np.abs(run.state[:, 4]).max() > 1.0 or np.abs(run.state[:, 3]).max() > 1.0
