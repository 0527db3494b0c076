"""``uv-casadi plan``: a plan too big is refused before any work; the NLP's build is timed."""

from __future__ import annotations

from pathlib import Path

import pytest

import uv_casadi.validation
from uv_casadi import CompilerWarning

from .cli_run import assert_bad_input, assert_json_error, run

QUICK = ("--intervals", "20", "--substeps", "1", "--model", "ideal")
GIB = 2**30


def _no_nlp(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any attempt to build an NLP fails the test: a refusal must come before."""

    def built(*args: object, **kwargs: object) -> None:
        raise AssertionError("an NLP was built")

    monkeypatch.setattr("uv_casadi.ocp.planner.Transcription", built)


def test_a_hundred_thousand_intervals_are_refused_up_front(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 13: ``--intervals 100000`` ran for 400 s and 6.6 GB; now exit 2, naming the flag."""
    _no_nlp(monkeypatch)
    ran = run(capsys, "plan", "--target", "1,0,0,0,0,0", "--intervals", "100000", "--json")
    report = assert_json_error(ran, "--intervals")
    assert "100000 intervals of 4 RK4 steps" in report["message"]
    assert_bad_input(ran, "--intervals")


def test_the_memory_estimate_names_the_machine(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_nlp(monkeypatch)
    monkeypatch.setattr(uv_casadi.validation, "available_memory", lambda: 2 * GIB)
    ran = run(capsys, "plan", "--target", "1,0,0,0,0,0", "--intervals", "20000")
    assert_bad_input(ran, "--intervals")
    assert "GiB of arrays" in ran.err and "the 2 GiB this machine has available" in ran.err


def test_the_time_estimate_where_memory_is_plenty(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_nlp(monkeypatch)
    monkeypatch.setattr(uv_casadi.validation, "available_memory", lambda: 1024 * GIB)
    ran = run(capsys, "plan", "--target", "1,0,0,0,0,0", "--intervals", "100000")
    assert_bad_input(ran, "--intervals")
    assert "(400000 steps)" in ran.err and "2.7 h" in ran.err
    ran = run(capsys, "plan", "--target", "1,0,0,0,0,0", "--intervals", "10", "--substeps",
              "20000")  # fmt: skip
    assert_bad_input(ran, "--substeps")


def test_a_negative_infinity_is_a_value_not_a_flag(capsys: pytest.CaptureFixture[str]) -> None:
    """``--target -inf,0,...`` was "expected one argument"; now the value's own error."""
    ran = run(capsys, "plan", "--target", "-inf,0,0,0,0,0", *QUICK)
    assert_bad_input(ran, "--target")
    assert "finite" in ran.err and "expected one argument" not in ran.err


def test_the_json_reports_the_nlp_build_and_compile_times(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The NLP's build (and with --compiled its compilation) is timed apart from the solve."""
    ran = run(capsys, "plan", "--target", "2,0,0,0,0,0", *QUICK, "--json")
    assert ran.code == 0, ran.err
    timings = ran.json()["timings"]
    assert set(timings) == {"build_s", "nlp_s", "solve_s"} and timings["nlp_s"] > 0
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")  # the attempt is timed even when it fails
    with pytest.warns(CompilerWarning, match="interpreter"):
        ran = run(capsys, "plan", "--target", "2,0,0,0,0,0", *QUICK, "--compiled", "--json")
    assert ran.code == 0, ran.err
    timings = ran.json()["timings"]
    assert set(timings) == {"build_s", "nlp_s", "compile_s", "solve_s"}
    assert timings["compile_s"] == timings["nlp_s"] > 0
