"""Every file a command writes, checked before any work; written whole, or not at all.

Special files are made in a temporary folder (a FIFO), never a real device
node; the pseudo-filesystems are only ever refused, so nothing is written
under them.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import uv_casadi.simulation.runner
from uv_casadi import Trajectory
from uv_casadi.cli import simulate as simulate_command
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


# -- a long run streams to --out -----------------------------------------------------


@pytest.fixture
def small_stream(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Runs of more than 50 steps stream in pieces of 30; the figure gets 7 rows or 8.

    Returns the list of the pieces' lengths, as simulate_chunks yields them.
    """
    monkeypatch.setattr(simulate_command, "STREAM_STEPS", 50)
    monkeypatch.setattr(simulate_command, "CHUNK_STEPS", 30)
    monkeypatch.setattr(simulate_command, "PLOT_ROWS", 7)
    pieces: list[int] = []
    chunks = uv_casadi.simulation.runner.simulate_chunks

    def counted(*args: object, **kwargs: object) -> object:
        for piece in chunks(*args, **kwargs):  # type: ignore[arg-type]
            pieces.append(len(piece))
            yield piece

    monkeypatch.setattr(uv_casadi.simulation.runner, "simulate_chunks", counted)
    return pieces


@pytest.mark.parametrize(
    "argv",
    [
        ["--thrust", "14,21,33,22", "--x0", "0,0,0,10,0,30,0,0,0,0,0,0"],
        ["--thrust", "40,40,-40,40", "--model", "full", "--params", "{lag}"],  # + 4 columns
        ["--thrust-file", "{profile}", "--dt", "0.01"],
    ],
)
def test_a_long_run_streams_the_same_bytes(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, small_stream: list[int], argv: list[str]
) -> None:
    lag = tmp_path / "lag.toml"
    lag.write_text("[thrusters]\ntime_constant = 0.5\nthrust_max = 30\n")
    profile = tmp_path / "profile.csv"
    profile.write_text("t,f1,f2,f3,f4\n0,1,2,3,4\n0.3,-5,6,7,8\n1,0,0,0,0\n")
    argv = [a.format(lag=lag, profile=profile) for a in argv]
    if "--thrust-file" not in argv:
        argv += ["--t-final", "1"]
    whole, streamed = tmp_path / "whole.csv", tmp_path / "streamed.csv"
    with pytest.MonkeyPatch.context() as m:  # the whole run in memory
        m.setattr(simulate_command, "STREAM_STEPS", 10**9)
        ran = run(capsys, "simulate", *argv, "--out", str(whole), "--json")
    assert ran.code == 0, ran.err
    assert ran.json()["streamed"] is False and small_stream == []
    expected = ran.json()
    ran = run(capsys, "simulate", *argv, "--out", str(streamed), "--json")
    assert ran.code == 0, ran.err
    report = ran.json()
    assert report["streamed"] is True and report["steps"] == 100
    assert small_stream == [31, 30, 30, 10]  # 101 rows, in pieces of 30 steps
    assert streamed.read_bytes() == whole.read_bytes()  # to the byte
    assert report["final_state"] == expected["final_state"]
    assert report["t_final"] == expected["t_final"] == 1.0
    assert report["files"] == [str(streamed)]
    side = json.loads((tmp_path / "streamed.csv.json").read_text())
    assert side["file"] == "streamed.csv" and side["integrator"]["steps"] == 100
    assert side["integrator"]["chunk_steps"] == 30
    assert not [n for n in listing(tmp_path) if n.startswith(".")]  # no temporary file left


def test_a_streamed_plot_draws_every_kth_row_and_the_last(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    small_stream: list[int],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    drawn: list[Trajectory] = []

    def plot(self: Trajectory, path: str, *, title: str) -> None:
        drawn.append(self)
        Path(path).write_bytes(b"\x89PNG stand-in")

    monkeypatch.setattr(Trajectory, "plot", plot)
    png = tmp_path / "run.png"
    ran = run(capsys, *QUICK[:3], "--t-final", "1", "--plot", str(png), "--json")
    assert ran.code == 0, ran.err
    assert ran.json()["streamed"] is True and ran.json()["files"] == [str(png)]
    (traj,) = drawn
    # 100 steps, at most 7 rows: every 15th (0, 15, ..., 90) and the last (100)
    assert [round(t / 0.01) for t in traj.t] == [0, 15, 30, 45, 60, 75, 90, 100]
    ref = uv_casadi.simulate(uv_casadi.build_model(terms="restoring"), [1, 2, 3, 4], 1.0)
    assert (traj.state == ref.state[[0, 15, 30, 45, 60, 75, 90, 100]]).all()
    assert listing(tmp_path) == ["run.png", "run.png.json"]


def test_a_streamed_run_that_fails_writes_nothing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, small_stream: list[int]
) -> None:
    ran = run(capsys, "simulate", "--thrust", "1e308,1e308,1e308,1e308", "--t-final", "1",
              "--out", str(tmp_path / "a.csv"), "--json")  # fmt: skip
    assert ran.code == 1 and ran.json()["status"] == "numerical_failure"
    assert listing(tmp_path) == []  # neither the CSV nor its temporary file


def test_a_long_run_needs_constant_memory(tmp_path: Path) -> None:
    """2e6 steps of the ideal model: about 0.5 GB of arrays at once; streamed, one piece."""
    code = (
        "import resource, sys\n"
        "from uv_casadi.cli import main\n"
        "code = main(['simulate', '--thrust', '1,1,1,1', '--model', 'ideal',\n"
        "             '--t-final', '20000', '--json'])\n"
        # VmHWM: this process's own peak; ru_maxrss keeps the high-water mark of the
        # parent it was forked from (preserved across execve), here pytest's
        "hwm = [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
        "print(hwm[0] if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,\n"
        "      file=sys.stderr)\n"
        "sys.exit(code)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, check=False
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["streamed"] is True and report["steps"] == 2_000_000
    peak_mb = int(done.stderr.split()[-1]) / 1024  # kB on Linux
    assert peak_mb < 300, f"peak {peak_mb:.0f} MB"  # in memory: about 700 MB
