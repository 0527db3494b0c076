"""TOML parameter files: the complete file, round trips, errors that name the key."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import pytest

from uv_casadi import InputError, VehicleParams
from uv_casadi.model.paramfile import SCHEMA, load_params, params_from_toml, params_to_toml

ROUNDING = 1e-12


def test_default_file_is_complete_and_round_trips() -> None:
    text = params_to_toml()
    data = tomllib.loads(text)
    for key in SCHEMA:
        # every key is written, as a value or (derived) as a commented line
        assert key.key in data.get(key.table, {}) or f"# {key.key} = " in text, key.key
    assert params_from_toml(text) == VehicleParams()
    for line in text.splitlines():
        if "=" in line and not line.startswith("#"):
            assert "#" in line, line  # a unit or meaning beside every value


def test_custom_vehicle_round_trips(tmp_path: Path) -> None:
    p = VehicleParams(mass=30.0, buoyancy=290.0, r_b=(0.0, 0.0, -0.02), r_g=(0.01, 0, 0),
                      thrust_min=(-10, -10, 0, 0), thrust_max=40.0, thruster_time_constant=0.2,
                      added_mass=(1, 20, 20, 0, 1.5, 1.5), damping_linear=(1, 2, 3, 0.1, 0.5, 0.5),
                      cd_axial=0.25, current=(0.1, -0.2, 0.05), strip_points=6,
                      thrusters=VehicleParams().thruster_layout)  # fmt: skip
    path = tmp_path / "v.toml"
    path.write_text(params_to_toml(p))
    assert load_params(path) == p


def test_partial_file_keeps_defaults() -> None:
    p = params_from_toml("[rigid_body]\nmass = 30.0\n[environment]\ncurrent = [0.5, 0, 0]\n")
    assert p.mass == 30.0 and p.current == (0.5, 0.0, 0.0) and p.Ixx == 0.143
    assert p.buoyancy_force == pytest.approx(
        30.0 * 9.81, rel=ROUNDING, abs=ROUNDING
    )  # still neutral


@pytest.mark.parametrize(
    ("text", "names"),
    [
        ("[rigid_body]\nmasss = 1.0\n", "[rigid_body].masss"),
        ("[rigid_bodies]\nmass = 1.0\n", "[rigid_bodies]"),
        ('[rigid_body]\nmass = "heavy"\n', "[rigid_body].mass"),
        ("[rigid_body]\nmass = -1.0\n", "[rigid_body].mass"),
        ("[rigid_body]\nmass = nan\n", "[rigid_body].mass"),
        ("[rigid_body]\nmass =\n", "mass ="),
        ("[hydrodynamics]\nadded_mass = [1, 2]\n", "[hydrodynamics].added_mass"),
        ('[hydrodynamics]\nadded_mass = "guess"\n', "[hydrodynamics].added_mass"),
        ("[hydrodynamics]\nstrip_points = 2.5\n", "[hydrodynamics].strip_points"),
        ("[environment]\ncurrent = [0.1, 0.2]\n", "[environment].current"),
        ("[thrusters]\nthrust_min = 10\nthrust_max = 5\n", "thrust_min"),
        ("[thrusters]\npositions = [[0, 0, 0]]\n", "positions"),
    ],
)
def test_bad_files_name_the_key(text: str, names: str) -> None:
    with pytest.raises(InputError, match=rf"params file x\.toml: .*{re.escape(names)}") as info:
        params_from_toml(text, "x.toml")
    assert info.value.source == "params file x.toml"


def test_missing_file() -> None:
    with pytest.raises(InputError, match="cannot read"):
        load_params("/nonexistent/v.toml")


def test_infinite_bounds_mean_none() -> None:
    p = params_from_toml("[thrusters]\nthrust_min = -inf\nthrust_max = [inf, inf, inf, inf]\n")
    assert p.thrust_min is None and p.thrust_max is None
    assert math.isinf(p.thrust_bounds[1][0])


def test_binary_junk_is_named(tmp_path: Path) -> None:
    junk = tmp_path / "junk.toml"
    junk.write_bytes(b"\xff\xfe\x00\x81binary")
    with pytest.raises(InputError) as info:
        load_params(junk)
    assert info.value.argument == "path" and "not a text file" in info.value.detail


def test_a_default_that_no_longer_fits_is_named_by_its_key() -> None:
    """Issue 13: ``length = 0.2`` leaves the default hull_radius (0.1 m) too big; the message
    named it ``VehicleParams.hull_radius``, now by the file's key."""
    with pytest.raises(InputError) as err:
        params_from_toml("[geometry]\nlength = 0.2\n", "short.toml")
    assert err.value.argument == "[geometry].hull_radius"
    assert err.value.source == "params file short.toml"
