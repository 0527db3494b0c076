"""Every file a command writes, checked before any work; written whole, or not at all.

Special files are made in a temporary folder (a FIFO), never a real device
node; the pseudo-filesystems are only ever refused, so nothing is written
under them.
"""

from __future__ import annotations

import errno
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from uv_casadi import Trajectory
from uv_casadi.cli.common import PLOT_SUFFIXES
from uv_casadi.errors import InputError
from uv_casadi.plotting import save_figure

from .cli_run import HEADER, assert_bad_input, assert_json_error, run

QUICK = ("simulate", "--thrust", "1,2,3,4", "--t-final", "0.1", "--model", "ideal")
"""A run of 10 steps: the paths are refused before it, or it costs nothing."""


def listing(folder: Path) -> list[str]:
    """Every name in ``folder`` (temporary files included), sorted."""
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "fifo.csv"
    os.mkfifo(path)
    return path


def test_a_fifo_is_refused_before_the_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, fifo: Path
) -> None:
    ran = run(capsys, *QUICK, "--out", str(fifo), "--json")
    assert_bad_input(ran, "--out")
    assert "is a FIFO, not a regular file" in ran.err
    assert_json_error(ran, "--out")
    assert fifo.is_fifo() and listing(tmp_path) == ["fifo.csv"]
    # a FIFO as the sidecar: the CSV is not written either
    (tmp_path / "a.csv.json").unlink(missing_ok=True)
    os.mkfifo(tmp_path / "a.csv.json")
    ran = run(capsys, *QUICK, "--out", str(tmp_path / "a.csv"))
    assert_bad_input(ran, "--out")
    assert "sidecar" in ran.err and "FIFO" in ran.err
    assert listing(tmp_path) == ["a.csv.json", "fifo.csv"]


@pytest.mark.parametrize(
    ("flag", "path"),
    [("--out", "/proc/x.csv"), ("--out", "/sys/x.csv"), ("--out", "/dev/null"),
     ("--out", "/dev/x.csv"), ("--plot", "/sys/x.png"), ("--plot", "/proc/x.png")],
)  # fmt: skip
def test_nothing_is_written_under_a_pseudo_filesystem(
    capsys: pytest.CaptureFixture[str], flag: str, path: str
) -> None:
    """Refused in words before the run (as root, /dev/null was once replaced)."""
    ran = run(capsys, *QUICK, flag, path)
    assert_bad_input(ran, flag)
    assert "not a place for files" in ran.err or "not a regular file" in ran.err


def test_a_bad_plot_leaves_an_existing_out_untouched(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    good = tmp_path / "good.csv"
    good.write_text("precious\n")
    for plot in ("/sys/x.png", str(tmp_path / "no" / "x.png"), str(tmp_path / "x.jpg")):
        ran = run(capsys, *QUICK, "--out", str(good), "--plot", plot, "--json")
        assert_bad_input(ran, "--plot")
        assert_json_error(ran, "--plot")
        assert good.read_text() == "precious\n" and listing(tmp_path) == ["good.csv"]


def test_a_folder_as_a_file_or_its_sidecar(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    (tmp_path / "k.csv.json").mkdir()
    ran = run(capsys, *QUICK, "--out", str(tmp_path / "k.csv"))
    assert_bad_input(ran, "--out")
    assert "k.csv.json: is a folder" in ran.err and listing(tmp_path) == ["k.csv.json"]
    assert_bad_input(run(capsys, *QUICK, "--plot", str(tmp_path / "k.csv.json")), "--plot")


def test_a_symlink_is_written_through(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "target.csv"
    target.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    ran = run(capsys, *QUICK, "--out", str(link))
    assert ran.code == 0, ran.err
    assert link.is_symlink() and link.resolve() == target
    assert target.read_text().startswith(HEADER)
    assert listing(tmp_path) == ["link.csv", "link.csv.json", "target.csv"]


@pytest.mark.parametrize(
    ("out", "plot", "says"),
    [
        ("x.png", "x.png", "x.png would be written as --plot's file and as --out's file"),
        ("a.csv", "a.csv.json", "a.csv.json would be written as --plot's file and as --out's "
         "sidecar"),
        ("a.png.json", "a.png", "a.png.json would be written as --plot's sidecar and as --out's "
         "file"),
        ("target.png", "link.png", "would be written as --plot's file and as --out's file"),
    ],
)  # fmt: skip
def test_two_outputs_of_one_run_cannot_share_a_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, out: str, plot: str, says: str
) -> None:
    (tmp_path / "link.png").symlink_to(tmp_path / "target.png")
    ran = run(capsys, *QUICK, "--out", str(tmp_path / out), "--plot", str(tmp_path / plot))
    assert_bad_input(ran, "--plot")
    assert says in ran.err and listing(tmp_path) == ["link.png"]


def test_plan_checks_its_files_before_solving(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, fifo: Path
) -> None:
    target = ("plan", "--target", "1,0,0,0,0,0", "--json")
    for argv, flag in [
        (["--out", str(fifo)], "--out"),
        (["--out", "/proc/p.csv"], "--out"),
        (["--plot", str(tmp_path / "p.gif")], "--plot"),
        (["--out", str(tmp_path / "p.csv"), "--plot", str(tmp_path / "p.csv")], "--plot"),
    ]:
        ran = run(capsys, *target, *argv)
        assert_bad_input(ran, flag)
        assert_json_error(ran, flag)
        assert "solve" not in ran.out and listing(tmp_path) == ["fifo.csv"]


@pytest.mark.parametrize(
    ("out_dir", "says"),
    [("/proc/xx", "is under /proc"), ("/sys/xx", "is under /sys"),
     ("{tmp}/file/sub", "is not a folder"), ("{tmp}/file", "exists and is not a folder")],
)  # fmt: skip
def test_cases_out_dir_is_checked_before_any_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, out_dir: str, says: str
) -> None:
    (tmp_path / "file").write_text("")
    ran = run(capsys, "cases", "--out-dir", out_dir.format(tmp=tmp_path), "--json")
    assert_bad_input(ran, "--out-dir")
    assert_json_error(ran, "--out-dir")
    assert says in ran.err and listing(tmp_path) == ["file"]


def test_cases_files_in_the_out_dir_are_checked_before_any_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    (tmp_path / "case3_ideal.csv.json").mkdir()  # the last run's sidecar
    ran = run(capsys, "cases", "--out-dir", str(tmp_path), "--model", "ideal", "--no-plot")
    assert_bad_input(ran, "--out-dir")
    assert "case3_ideal.csv.json: is a folder" in ran.err
    assert listing(tmp_path) == ["case3_ideal.csv.json"]  # not even case1's files
    (tmp_path / "case3_ideal.csv.json").rmdir()
    os.mkfifo(tmp_path / "case2_compare.png")  # the figure comparing two models
    two = ("cases", "--out-dir", str(tmp_path), "--model", "ideal", "--model", "full",
           "--t-final", "0.1")  # fmt: skip
    ran = run(capsys, *two)
    assert_bad_input(ran, "--out-dir")
    assert "case2_compare.png: is a FIFO" in ran.err
    assert listing(tmp_path) == ["case2_compare.png"]
    ran = run(capsys, *two, "--no-plot")  # no figures: no comparison either
    assert ran.code == 0, ran.err
    assert len(listing(tmp_path)) == 1 + 6 * 2
    deeper = tmp_path / "new" / "deeper"
    ran = run(capsys, "cases", "--out-dir", str(deeper), "--model", "ideal", "--no-plot",
              "--t-final", "0.1")  # fmt: skip
    assert ran.code == 0 and len(listing(deeper)) == 3 * 2


def test_a_write_that_fails_anyway_names_the_flag(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A disk full after the checks: one line naming --out, no traceback."""

    def full(self: Trajectory, path: str) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Trajectory, "to_csv", full)
    ran = run(capsys, *QUICK, "--out", str(tmp_path / "a.csv"), "--json")
    assert_bad_input(ran, "--out")
    assert "a.csv: not written (No space left on device)" in ran.err
    assert_json_error(ran, "--out")


# -- figures: the suffix names the format --------------------------------------------


def test_the_plot_suffix_names_the_format(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    pdf = tmp_path / "run.PDF"
    ran = run(capsys, *QUICK, "--plot", str(pdf))
    assert ran.code == 0, ran.err
    assert pdf.read_bytes()[:5] == b"%PDF-" and (tmp_path / "run.PDF.json").exists()
    for bad in ("run.jpg", "run", "run.png.tmp"):
        ran = run(capsys, *QUICK, "--plot", str(tmp_path / bad))
        assert_bad_input(ran, "--plot")
        assert "the suffix names the figure's format: .png, .pdf or .svg" in ran.err
    assert listing(tmp_path) == ["run.PDF", "run.PDF.json"]


def test_save_figure_writes_the_format_of_the_suffix(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1))
    fig.add_subplot().plot([0, 1], [1, 0])
    save_figure(fig, tmp_path / "f.svg")
    root = ET.parse(tmp_path / "f.svg").getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    save_figure(fig, tmp_path / "f.Png")
    assert (tmp_path / "f.Png").read_bytes()[:4] == b"\x89PNG"
    save_figure(fig, tmp_path / "f.pdf")
    assert (tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"
    for bad in ("f.jpg", "f", "f.eps"):
        with pytest.raises(InputError, match=r"^path .* \.png, \.pdf or \.svg, got "):
            save_figure(fig, tmp_path / bad)
    assert listing(tmp_path) == ["f.Png", "f.pdf", "f.svg"]
    assert PLOT_SUFFIXES == (".png", ".pdf", ".svg")  # the command line's, the same
