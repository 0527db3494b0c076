"""The parameter vector p: its layout, names and units, and the round trip to VehicleParams."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import InputError, VehicleParams
from uv_casadi.model import ThrusterLayout, parameter_layout
from uv_casadi.model.paramfile import SCHEMA

OFF_DEFAULT = VehicleParams(
    mass=30.0, r_g=(0.01, 0.0, 0.02), buoyancy=290.0, added_mass=(1, 2, 3, 0.1, 0.5, 0.6),
    cd_axial=0.35, thrust_min=-20.0, thrust_max=(30, 31, 32, 33), thrust_gain=(1, 1.02, 0.98, 1),
    thrust_offset=0.1, current=(0.1, -0.2, 0.0), x_body_lift=-0.2,
)  # fmt: skip


def test_layout_names_units_and_size() -> None:
    layout = parameter_layout(4)
    names = layout.names()
    assert len(names) == len(layout.units()) == layout.size == VehicleParams().to_vector().size
    assert len(set(names)) == len(names)
    assert names[0] == "rigid_body.mass" and "hydrodynamics.added_mass[1]" in names
    assert "thrusters.positions[2][0]" in names and "environment.current[2]" in names
    assert layout.units()[layout.index("rigid_body.mass")] == "kg"
    # every key is a key of the parameter file (table.key), or one it resolves to
    file_keys = {f"{k.table}.{k.key}" for k in SCHEMA} | {
        "thrusters.positions", "thrusters.directions",
    }  # fmt: skip
    assert {e.key for e in layout.entries} <= file_keys
    # a thruster more: three entries more in positions and in directions, one in each of
    # thrust_min, thrust_max, gain and offset
    assert parameter_layout(5).size == layout.size + 3 + 3 + 4


def test_values_sit_at_their_names() -> None:
    p = OFF_DEFAULT.to_vector()
    layout = parameter_layout(4)
    assert p[layout.index("rigid_body.mass")] == 30.0
    assert p[layout.index("rigid_body.r_g[2]")] == 0.02
    assert p[layout.index("hydrostatics.buoyancy")] == 290.0
    assert p[layout.index("hydrodynamics.added_mass[4]")] == 0.5
    assert p[layout.index("thrusters.gain[1]")] == 1.02
    assert p[layout.index("thrusters.thrust_max[3]")] == 33.0
    assert p[layout.index("environment.current[1]")] == -0.2
    assert layout.indices(["environment.current"]) == [
        layout.index(f"environment.current[{i}]") for i in range(3)
    ]


def test_estimates_enter_resolved() -> None:
    params = VehicleParams()
    p = params.to_vector()
    layout = parameter_layout(4)
    np.testing.assert_array_equal(
        p[layout.entry("hydrodynamics.added_mass").slice], params.added_mass_diagonal
    )
    np.testing.assert_array_equal(
        p[layout.entry("hydrodynamics.damping_linear").slice], params.linear_damping
    )
    assert p[layout.index("hydrostatics.buoyancy")] == params.weight
    assert p[layout.index("hydrostatics.r_b[2]")] == -params.h_cb
    assert p[layout.index("thrusters.thrust_min[0]")] == -np.inf  # no bound
    np.testing.assert_array_equal(
        p[layout.entry("thrusters.positions").slice].reshape(4, 3),
        np.array(params.thruster_layout.positions),
    )


@pytest.mark.parametrize("params", [VehicleParams(), OFF_DEFAULT], ids=["paper", "off-default"])
def test_round_trip(params: VehicleParams) -> None:
    p = params.to_vector()
    back = VehicleParams.from_vector(p, like=params)
    np.testing.assert_array_equal(back.to_vector(), p)
    assert back.strip_points == params.strip_points
    assert isinstance(back.thrusters, ThrusterLayout)


def test_bad_vectors_name_the_argument() -> None:
    layout = parameter_layout(4)
    p = VehicleParams().to_vector()
    with pytest.raises(InputError) as info:
        layout.check(p[:-1])
    assert info.value.argument == "p" and f"{layout.size}" in info.value.detail
    q = p.copy()
    q[layout.index("rigid_body.mass")] = np.inf
    with pytest.raises(InputError, match=r"rigid_body\.mass"):
        layout.check(q)
    q[layout.index("rigid_body.mass")] = np.nan
    with pytest.raises(InputError):
        layout.check(q)
    with pytest.raises(InputError, match=r"rigid_body\.mass"):
        layout.index("rigid_body.mass[0]")
    with pytest.raises(InputError, match="rigid_body"):
        layout.index("rigid_body.masss")
    q = p.copy()
    q[layout.index("rigid_body.mass")] = -1.0
    with pytest.raises(InputError, match=r"VehicleParams\.mass"):
        VehicleParams.from_vector(q)
