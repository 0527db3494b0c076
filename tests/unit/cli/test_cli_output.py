"""The sidecar record: one builder, the same keys for every command's files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uv_casadi import build_model
from uv_casadi.cli.output import command_line, sidecar_record, write_with_sidecar

from .cli_run import run

BASE_KEYS = ["file", "package", "version", "command", "model", "params", "current"]
"""What every sidecar of a model's file begins with, in this order."""


def test_sidecar_record() -> None:
    model = build_model(terms="full")
    record = sidecar_record(["simulate", "--out", "a b.csv"], model, integrator={"dt": 0.01})
    assert list(record) == ["command", "model", "params", "current", "integrator"]
    assert record["command"] == "uv-casadi simulate --out 'a b.csv'"
    assert record["model"] == model.describe() and record["params"] == model.params_dict()
    assert record["current"] == [0.0, 0.0, 0.0]
    assert sidecar_record(["x"], build_model(terms="ideal"))["current"] is None
    assert sidecar_record(["cases"], case="case1") == {
        "command": "uv-casadi cases",
        "case": "case1",
    }
    assert command_line([]) == "uv-casadi"


def test_write_with_sidecar(tmp_path: Path) -> None:
    path = tmp_path / "x.txt"
    written = write_with_sidecar(path, lambda p: Path(p).write_text("x"), {"command": "c"})
    assert written == str(path) and path.read_text() == "x"
    side = json.loads((tmp_path / "x.txt.json").read_text())
    assert side["file"] == "x.txt" and side["command"] == "c" and side["package"] == "uv_casadi"


def test_every_command_writes_the_same_record(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    sim, plan = tmp_path / "sim.csv", tmp_path / "plan.csv"
    runs = [
        ["simulate", "--thrust", "1,1,1,1", "--t-final", "1", "--out", str(sim)],
        ["plan", "--target", "4,0,0,0,0,0", "--intervals", "20", "--substeps", "1",
         "--model", "ideal", "--out", str(plan)],
        ["cases", "--out-dir", str(tmp_path / "cases"), "--model", "ideal", "--t-final", "1",
         "--no-plot"],
    ]  # fmt: skip
    for argv in runs:
        ran = run(capsys, *argv)
        assert ran.code == 0, ran.err
    sides = {
        "simulate": json.loads((tmp_path / "sim.csv.json").read_text()),
        "plan": json.loads((tmp_path / "plan.csv.json").read_text()),
        "cases": json.loads((tmp_path / "cases" / "case2_ideal.csv.json").read_text()),
    }
    for (name, side), argv in zip(sides.items(), runs, strict=True):
        assert list(side)[: len(BASE_KEYS)] == BASE_KEYS, name
        assert side["command"] == command_line(argv)
    assert list(sides["simulate"])[len(BASE_KEYS) :] == ["integrator"]
    assert list(sides["cases"])[len(BASE_KEYS) :] == ["integrator", "case"]
    assert list(sides["plan"])[len(BASE_KEYS) :] == [
        "planner", "solver", "target", "obstacles", "waypoints",
    ]  # fmt: skip
    # the same integrator for both (RK4, dt = 0.01, 100 steps)
    assert sides["simulate"]["integrator"] == sides["cases"]["integrator"]
