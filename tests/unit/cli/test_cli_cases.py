"""``uv-casadi cases`` through main([...]): the paper's section 6.2, files and bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import uv_casadi.simulation.runner
from uv_casadi import Trajectory
from uv_casadi.cli import cases as cases_command
from uv_casadi.errors import InputError

from .cli_run import assert_bad_input, assert_json_error, run


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["cases", "--model", "sporty"], "--model"),
        (["cases", "--model", "ideal", "--model", "sporty"], "--model"),
        (["cases", "--dt", "-1"], "--dt"),
        (["cases", "--t-final", "0"], "--t-final"),
        (["cases", "--t-final", "0.015"], "--t-final"),
        (["cases", "--kinematics", "rodrigues"], "--kinematics"),
        (["cases", "--current", "0.1,0,0"], "--current"),
        (["cases", "--params", "/nonexistent.toml"], "--params"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], names: str
) -> None:
    out_dir = tmp_path / "out"
    ran = run(capsys, *argv, "--out-dir", str(out_dir), "--json")
    assert_bad_input(ran, names)
    assert_json_error(ran, names)
    assert not out_dir.exists()


def test_out_dir_must_be_a_folder(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    a_file = tmp_path / "f"
    a_file.write_text("")
    assert_bad_input(run(capsys, "cases", "--out-dir", str(a_file)), "--out-dir")


@pytest.mark.parametrize(("argument", "flag"), sorted(cases_command.FLAGS.items()))
def test_every_argument_of_the_table_names_its_flag(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    argument: str,
    flag: str,
) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise InputError(argument, "is not what was expected")

    monkeypatch.setattr(uv_casadi.simulation.runner, "simulate", refuse)
    ran = run(capsys, "cases", "--out-dir", str(tmp_path / "o"), "--model", "ideal")
    assert ran.err == f"uv-casadi: error: argument {flag}: is not what was expected\n"


def test_cases_reproduce_section_6_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, err = run(capsys, "cases", "--out-dir", str(tmp_path), "--no-plot")
    assert code == 0, err
    csvs = sorted(p.name for p in tmp_path.glob("*.csv"))
    models = ("ideal", "restoring", "full")
    assert csvs == sorted(f"case{i}_{m}.csv" for m in models for i in (1, 2, 3))
    assert "case2" in out and "[14, 21, 33, 22]" in out
    assert len([ln for ln in out.splitlines() if re.match(r"case\d ", ln)]) == 9
    side = json.loads((tmp_path / "case1_ideal.csv.json").read_text())
    assert side["case"]["thrust"] == [14.0, 14.0, 22.0, 22.0]
    t = Trajectory.from_csv(tmp_path / "case3_restoring.csv")
    assert t.t[-1] == pytest.approx(20.0) and len(t) == 2001
    assert not list(tmp_path.glob("*.png"))


def test_cases_plots(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A figure per case and model, and one comparing the models per case.

    The per-model figure is :meth:`Trajectory.plot`, drawn for real by the
    simulate test (and tested in test_plotting); here it is replaced by a
    stand-in that records its title (six figures of matplotlib cost ~4 s).
    The comparisons are drawn for real.
    """
    titles: list[str] = []

    def plot(self: Trajectory, path: str, *, title: str) -> None:
        titles.append(title)
        Path(path).write_bytes(b"\x89PNG stand-in")

    monkeypatch.setattr(Trajectory, "plot", plot)
    ran = run(capsys, "cases", "--out-dir", str(tmp_path), "--model", "restoring",
              "--model", "full", "--t-final", "2", "--json")  # fmt: skip
    assert ran.code == 0, ran.err
    assert len(list(tmp_path.glob("case?_restoring.png"))) == 3
    assert len(list(tmp_path.glob("case?_compare.png"))) == 3  # restoring against full
    runs = ran.json()["runs"]
    assert len(runs) == 6
    assert runs[0]["files"] == [str(tmp_path / "case1_restoring.csv"),
                                str(tmp_path / "case1_restoring.png")]  # fmt: skip
    assert len(titles) == 6 and titles[1].startswith("case2 [14, 21, 33, 22] N, restoring")
    assert (tmp_path / "case3_full.png.json").exists()
    compare = tmp_path / "case2_compare.png"
    assert compare.read_bytes()[:4] == b"\x89PNG" and compare.stat().st_size > 10_000
    side = json.loads((tmp_path / "case2_compare.png.json").read_text())
    assert side["case"] == "case2" and side["models"] == ["restoring", "full"]
    assert side["command"].startswith("uv-casadi cases --out-dir ")


def test_a_numerical_failure_names_the_case(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    ran = run(capsys, "cases", "--out-dir", str(tmp_path), "--model", "ideal",
              "--kinematics", "euler", "--no-plot", "--json")  # fmt: skip
    assert ran.code == 1 and len(ran.err.strip().splitlines()) == 1
    report = ran.json()
    assert report["status"] == "numerical_failure" and report["exit_code"] == 1
    assert report["message"].startswith("case1 ideal: ") and report["message"] in ran.err


def test_cases_refuse_a_vehicle_of_other_than_four_thrusters(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The paper's cases are four thrusts: REMUS 100 (one thruster) is refused, naming --params."""
    ran = run(capsys, "cases", "--params", "remus100", "--out-dir", str(tmp_path / "out"))
    assert_bad_input(ran, "--params")
    assert "4 thrusters" in ran.err and "has 1" in ran.err
    assert not (tmp_path / "out").exists()
