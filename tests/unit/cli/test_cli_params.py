"""``uv-casadi params`` (the file, ``--vector``) through main([...]); --params elsewhere."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from uv_casadi import VehicleParams
from uv_casadi.model import parameter_layout
from uv_casadi.model.paramfile import load_params

from .cli_run import assert_bad_input, assert_json_error, run

SURGE_RTOL = 1e-12  # u = F t / m exactly in the ideal model (RK4 is exact on a line)


def test_params_prints_the_full_file_and_reads_it_back(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, out, err = run(capsys, "params")
    assert code == 0, err
    path = tmp_path / "v.toml"
    path.write_text(out.replace("mass = 28.6", "mass = 30.0"))
    assert load_params(path) == VehicleParams(mass=30.0)
    code, out2, err = run(capsys, "params", "--params", str(path))
    assert code == 0 and "mass = 30.0" in out2
    ran = run(capsys, "simulate", "--thrust", "10,10,10,10", "--t-final", "1",
              "--model", "ideal", "--params", str(path), "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    assert ran.json()["final_state"]["u"] == pytest.approx(40 / 30.0, rel=SURGE_RTOL)
    bad = tmp_path / "bad.toml"
    bad.write_text("[rigid_body]\nmass = -3\n")
    code, _, err = run(capsys, "simulate", "--thrust", "1,1,1,1", "--params", str(bad))
    assert code == 2 and "[rigid_body].mass" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("[rigid_body]\nmass = -3\n", "[rigid_body].mass"),
        ("[rigid_body]\nmass = 'heavy'\n", "[rigid_body].mass"),
        ("[rigid_body]\nmas = 30\n", "[rigid_body].mas"),
        ("[engine]\npower = 3\n", "[engine]"),
        ("mass = = 3\n", "TOML"),
    ],
)
def test_every_parameter_file_error_is_params(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str, says: str
) -> None:
    """Whatever key of the file is wrong, the flag is --params and the key is named."""
    path = tmp_path / "p.toml"
    path.write_text(text)
    for argv in (
        ["params"],
        ["simulate", "--thrust", "1,1,1,1"],
        ["plan", "--target", "1,0,0,0,0,0"],
    ):
        ran = run(capsys, *argv, "--params", str(path))
        assert_bad_input(ran, "--params")
        assert ran.err.startswith("uv-casadi: error: argument --params: ") and says in ran.err


def test_a_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert_bad_input(run(capsys, "params", "--params", "/nonexistent.toml"), "--params")
    ran = run(capsys, "linearize", "--params", "/nonexistent.toml", "--json")
    assert_json_error(ran, "--params")
    assert "/nonexistent.toml" in ran.err


# -- params --vector -------------------------------------------------------------------


def printed_vector(out: str) -> tuple[list[str], list[str], list[float]]:
    """The table's rows read back: index (checked in order), names, units, values."""
    header, *lines = out.splitlines()
    assert header.split() == ["index", "name", "unit", "value"]
    names, units, values = [], [], []
    for i, line in enumerate(lines):
        index, name, *unit, value = line.split()
        assert int(index) == i
        names.append(name)
        units.append(" ".join(unit))
        values.append(float(value))  # repr precision: exact; "inf" and "-inf" read back
    return names, units, values


def strict_json(text: str) -> Any:
    """``json.loads`` refusing the non-standard ``Infinity``, ``-Infinity`` and ``NaN``."""

    def refuse(name: str) -> None:
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_params_vector_prints_the_layout_with_the_default_values(
    capsys: pytest.CaptureFixture[str],
) -> None:
    layout = parameter_layout(4)
    ran = run(capsys, "params", "--vector")
    assert ran.code == 0 and ran.err == "", ran.err
    names, units, values = printed_vector(ran.out)
    assert len(names) == layout.size
    assert names == layout.names() and units == layout.units()
    assert values == VehicleParams().to_vector().tolist()  # exactly, inf included
    assert values[layout.index("thrusters.thrust_min[0]")] == -math.inf
    assert values[layout.index("thrusters.thrust_max[3]")] == math.inf
    lines = ran.out.splitlines()
    starts = {len(line) - len(repr(v)) for line, v in zip(lines[1:], values, strict=True)}
    assert starts == {lines[0].index("value")}  # one column, under its header


def test_params_vector_json_is_strict(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="Infinity"):
        strict_json(json.dumps({"value": math.inf}))  # the check does refuse infinity
    layout = parameter_layout(4)
    ran = run(capsys, "params", "--vector", "--json")
    assert ran.code == 0, ran.err
    data = strict_json(ran.out)
    assert list(data) == ["command", "layout", "size"]
    assert data["command"] == "params" and data["size"] == layout.size == len(data["layout"])
    rows = data["layout"]
    assert [r["index"] for r in rows] == list(range(layout.size))
    assert [r["name"] for r in rows] == layout.names()
    assert [r["unit"] for r in rows] == layout.units()
    values = [float(r["value"]) for r in rows]
    assert values == VehicleParams().to_vector().tolist()
    bounds = [r["value"] for r in rows if r["name"].startswith("thrusters.thrust_")]
    assert set(bounds) == {"inf", "-inf"}  # unbounded: strings; every other value a number
    assert all(isinstance(r["value"], float) for r in rows if r["value"] not in bounds)


def test_params_vector_of_a_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A file's change shows at its index; a finite thrust bound is a number in the JSON."""
    layout = parameter_layout(4)
    toml = run(capsys, "params").out
    path = tmp_path / "v.toml"
    path.write_text(
        toml.replace("mass = 28.6", "mass = 30.5").replace(
            "thrust_max = [inf, inf, inf, inf]", "thrust_max = [40.0, 40.0, 40.0, 25.0]"
        )
    )
    ran = run(capsys, "params", "--vector", "--params", str(path))
    assert ran.code == 0, ran.err
    _, _, values = printed_vector(ran.out)
    assert values[layout.index("rigid_body.mass")] == 30.5
    thrust_max = layout.entry("thrusters.thrust_max").slice
    assert values[thrust_max] == [40.0, 40.0, 40.0, 25.0]
    # the rest as the file's vehicle has it (neutral buoyancy follows the mass)
    expected = VehicleParams(mass=30.5, thrust_max=(40.0, 40.0, 40.0, 25.0)).to_vector()
    assert values == load_params(path).to_vector().tolist() == expected.tolist()
    data = strict_json(run(capsys, "params", "--vector", "--json", "--params", str(path)).out)
    assert data["layout"][layout.index("thrusters.thrust_max[3]")]["value"] == 25.0
    assert data["layout"][layout.index("rigid_body.mass")]["value"] == 30.5


def test_params_vector_bad_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[rigid_body]\nmass = -3\n")
    ran = run(capsys, "params", "--vector", "--params", str(bad))
    assert_bad_input(ran, "--params")
    assert ran.out == "" and "[rigid_body].mass" in ran.err
    ran = run(capsys, "params", "--vector", "--json", "--params", "/nonexistent.toml")
    assert_json_error(ran, "--params")
    ran = run(capsys, "params", "--json")
    assert_bad_input(ran, "--json")
    assert_json_error(ran, "--json")


def test_params_help_says_what_the_vector_is(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "params", "--help")
    text = " ".join(out.split())
    assert code == 0 and "--vector" in text and "run-time input of every model Function" in text
    assert "one compiled model serves every vehicle" in text and '"inf" and "-inf"' in text
