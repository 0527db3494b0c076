"""``uv-casadi params`` through main([...]), and --params in the other commands."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_run import assert_bad_input, assert_json_error, run

from uv_casadi import VehicleParams
from uv_casadi.model.paramfile import load_params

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
