"""uv-casadi sweep: a study file to one Parquet row per case, bad files refused in one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uv_casadi.studies import load_study, run_study

from .cli_run import assert_bad_input, run

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")

STUDY = """
[study]
model = "restoring"
seed = 3
samples = 12
t_final = 0.5
thrust = [14, 21, 33, 22]
chunk = 4
[vary]
"hydrodynamics.added_mass[1]" = { uniform = [20.0, 26.0] }
"x0[6]" = { normal = [0.5, 0.1] }
[record]
summary = ["final_pose", "speed"]
"""


def write(folder: Path, text: str = STUDY) -> Path:
    path = folder / "study.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_sweep_writes_one_row_per_case_with_a_progress_bar(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study = write(tmp_path)
    out = tmp_path / "results.parquet"
    ran = run(capsys, "sweep", str(study), "--out", str(out))
    assert ran.code == 0, ran.err
    assert "12 cases (12 run now, 0 finished before; 0 failed)" in ran.out
    assert f"wrote {out}" in ran.out and (tmp_path / "results.parquet.json").is_file()
    assert "12/12 cases" in ran.err and "100%" in ran.err  # the bar, on stderr
    table = pd.read_parquet(out)
    assert len(table) == 12 and list(table.columns[:3]) == ["case", *[
        "hydrodynamics.added_mass[1]", "x0[6]"]]  # fmt: skip
    # the same rows as the library's sweep of the same file
    lib = run_study(load_study(study), tmp_path / "lib.parquet").table()
    pd.testing.assert_frame_equal(table, lib, check_exact=True)
    # the initial surge speed raises the distance run: final x grows with x0[6]
    order = np.argsort(table["x0[6]"].values)
    assert np.corrcoef(table["x0[6]"].values[order], table["final_x"].values[order])[0, 1] > 0.9


def test_json_and_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    study = write(tmp_path)
    out = tmp_path / "r.parquet"
    first = run(capsys, "sweep", str(study), "--out", str(out), "--json", "--quiet")
    assert first.code == 0 and first.err == ""
    report = first.json()
    assert report["status"] == "ok" and report["command"] == "sweep"
    assert (report["cases"], report["run"], report["failed"]) == (12, 12, 0)
    again = run(capsys, "sweep", str(study), "--out", str(out), "--json", "--quiet", "--resume")
    assert again.code == 0 and again.json()["run"] == 0 and again.json()["resumed"] == 12


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (('"x0[6]"', '"x0[12]"'), "[vary] x0[12]"),
        (("normal = [0.5, 0.1]", "normal = [0.5]"), "normal must be [mean, sd]"),
        (("[20.0, 26.0]", "[-20.0, 26.0]"), "must be >= 0"),
        (("seed = 3", "seeds = 3"), "[study] seeds is an unknown key"),
        (("[record]", "[recording]"), "[recording] is an unknown table"),
    ],
)
def test_a_bad_study_file_exits_2_in_one_line_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: tuple[str, str], words: str
) -> None:
    study = write(tmp_path, STUDY.replace(*change))
    out = tmp_path / "bad.parquet"
    ran = run(capsys, "sweep", str(study), "--out", str(out))
    assert_bad_input(ran, "STUDY")
    assert words in ran.err and f"study file {study}" in ran.err
    assert not out.exists() and not (tmp_path / "bad.parquet.parts").exists()


def test_bad_flags(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    study = write(tmp_path)
    assert_bad_input(run(capsys, "sweep", str(tmp_path / "none.toml"), "--out", "x.parquet"),
                     "STUDY")  # fmt: skip
    assert_bad_input(
        run(capsys, "sweep", str(study), "--out", str(tmp_path / "no" / "x.parquet")), "--out"
    )
    assert_bad_input(
        run(capsys, "sweep", str(study), "--out", str(tmp_path / "x.parquet"), "--scheduler",
            "slurm"), "--scheduler",
    )  # fmt: skip
    assert_bad_input(
        run(capsys, "sweep", str(study), "--out", str(tmp_path / "x.parquet"), "--workers", "0"),
        "--workers",
    )
    assert_bad_input(run(capsys, "sweep", str(study)), "--out")


@pytest.mark.slow
def test_sweep_on_a_dask_scheduler_by_address(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    distributed = pytest.importorskip("dask.distributed")
    study = write(tmp_path)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        out = tmp_path / "dask.parquet"
        ran = run(capsys, "sweep", str(study), "--out", str(out), "--scheduler",
                  cluster.scheduler_address, "--json", "--quiet")  # fmt: skip
    assert ran.code == 0, ran.err
    assert ran.json()["scheduler"] == cluster.scheduler_address
    lib = run_study(load_study(study), tmp_path / "lib.parquet").table()
    pd.testing.assert_frame_equal(pd.read_parquet(out), lib, check_exact=True)
