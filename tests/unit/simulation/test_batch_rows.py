"""check_parameter_rows: the whole batch checked at once, as each row's own check would."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import InputError, build_model
from uv_casadi.model import parameter_layout
from uv_casadi.simulation import simulate_batch
from uv_casadi.simulation.batch import check_parameter_rows

LAYOUT = parameter_layout(4)


def rows(n: int = 50) -> np.ndarray:
    model = build_model(terms="full")
    out = np.tile(model.p, (n, 1))
    out[:, LAYOUT.index("hydrodynamics.cd_axial")] = np.linspace(0.2, 0.4, n)
    return out


@pytest.mark.parametrize(
    ("entry", "value", "words"),
    [
        ("hydrodynamics.cl_body", np.nan, "must"),
        ("rigid_body.mass", np.inf, "finite but for the thrust bounds"),
        ("thrusters.time_constant", 0.2, "thruster lag"),
        ("rigid_body.r_g[2]", 0.01, "centre of gravity off the origin"),
        ("thrusters.thrust_max[1]", 30.0, "without saturation"),
    ],
)
def test_a_bad_row_is_named_as_its_own_check_names_it(entry: str, value: float, words: str) -> None:
    model = build_model(terms="full")
    p = rows()
    p[37, LAYOUT.index(entry)] = value
    with pytest.raises(InputError) as info:
        check_parameter_rows(model, p, "params")
    assert info.value.argument == "params[37]" and words in str(info.value)
    with pytest.raises(InputError) as own:
        model.parametric.check(p[37], "params[37]")
    assert str(own.value) == str(info.value)
    with pytest.raises(InputError, match=r"params\[37\]"):
        simulate_batch(model, [14, 21, 33, 22], params=p, t_final=0.1)


def test_good_rows_pass_and_shapes_are_checked() -> None:
    model = build_model(terms="full")
    check_parameter_rows(model, rows(), "params")  # no error
    with pytest.raises(InputError, match=r"shape \(B, "):
        check_parameter_rows(model, rows()[:, :-1], "params")
    with pytest.raises(InputError) as info:
        bad = rows(1)
        bad[0, 0] = np.nan
        check_parameter_rows(model, bad, "params")
    assert info.value.argument == "params"  # one row: named without an index
