"""File helpers: whole-or-nothing writes, JSON sidecars, the CSV reader's errors."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
from pathlib import Path
from typing import IO

import numpy as np
import pytest

import uv_casadi
from uv_casadi import InputError
from uv_casadi.files import (
    atomic_path,
    check_output_path,
    read_csv_table,
    sidecar_path,
    write_json_atomic,
    write_sidecar,
    write_text_atomic,
)


def names(folder: Path) -> list[str]:
    """Every entry of a folder, hidden ones included."""
    return sorted(p.name for p in folder.iterdir())


# -- atomic writes --------------------------------------------------------------
def test_atomic_write_lands_whole_with_the_usual_mode(tmp_path: Path) -> None:
    dest = tmp_path / "out.png"
    with atomic_path(dest) as tmp:
        assert tmp.parent == tmp_path  # beside the target: the rename is atomic
        assert tmp.name.startswith(".out.png.") and tmp.suffix == ".png"  # hidden, same format
        assert not dest.exists()  # nothing at the target until the end
        tmp.write_bytes(b"whole")
    assert dest.read_bytes() == b"whole"
    assert names(tmp_path) == ["out.png"]
    plain = tmp_path / "plain.png"
    plain.write_bytes(b"")  # a file made the ordinary way, under the same umask
    assert stat.S_IMODE(dest.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)


def test_atomic_path_takes_an_explicit_suffix(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "figure", suffix=".png") as tmp:
        assert tmp.suffix == ".png"
        tmp.write_text("x")
    assert names(tmp_path) == ["figure"]


@pytest.mark.parametrize("interrupt", [RuntimeError, KeyboardInterrupt])
def test_an_exception_leaves_the_target_untouched_and_no_temporary(
    tmp_path: Path, interrupt: type[BaseException]
) -> None:
    dest = tmp_path / "out.csv"
    dest.write_text("old\n")
    with pytest.raises(interrupt), atomic_path(dest) as tmp:
        tmp.write_text("partial")
        raise interrupt("interrupted")
    assert dest.read_text() == "old\n"
    assert names(tmp_path) == ["out.csv"]


def test_an_exception_creates_no_target(tmp_path: Path) -> None:
    dest = tmp_path / "new.csv"
    with pytest.raises(ValueError, match="bad row"), atomic_path(dest) as tmp:
        tmp.write_text("t,x\n")
        raise ValueError("bad row")
    assert names(tmp_path) == []


def test_missing_folder_is_an_input_error_and_writes_nothing(tmp_path: Path) -> None:
    dest = tmp_path / "absent" / "out.csv"
    with pytest.raises(InputError, match="does not exist") as info, atomic_path(dest):
        pytest.fail("the body must not run")
    assert info.value.argument == "path" and str(tmp_path / "absent") in str(info.value)
    assert names(tmp_path) == []


def test_a_bare_file_name_is_written_in_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)

    def writer(fh: IO[str]) -> None:
        fh.write("here\n")

    write_text_atomic("bare.txt", writer)
    assert (tmp_path / "bare.txt").read_text() == "here\n"
    assert names(tmp_path) == ["bare.txt"]


def test_text_writer_failing_midway_leaves_the_old_file(tmp_path: Path) -> None:
    dest = tmp_path / "run.csv"
    dest.write_text("t,x\n0,1\n")

    def writer(fh: IO[str]) -> None:
        fh.write("t,x\n0,")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_text_atomic(dest, writer)
    assert dest.read_text() == "t,x\n0,1\n"
    assert names(tmp_path) == ["run.csv"]


# -- JSON and sidecars ------------------------------------------------------------
def test_json_takes_numpy_and_paths(tmp_path: Path) -> None:
    dest = tmp_path / "data.json"
    data = {"x": np.array([1.0, 2.5]), "n": np.int64(3), "v": np.float64(0.5),
            "m": np.eye(2), "file": Path("a/b.csv")}  # fmt: skip
    write_json_atomic(dest, data)
    assert json.loads(dest.read_text()) == {
        "x": [1.0, 2.5], "n": 3, "v": 0.5, "m": [[1.0, 0.0], [0.0, 1.0]], "file": "a/b.csv",
    }  # fmt: skip
    assert dest.read_text().endswith("}\n")


def test_json_of_something_unserialisable_writes_nothing(tmp_path: Path) -> None:
    dest = tmp_path / "data.json"
    dest.write_text("{}\n")
    with pytest.raises(TypeError, match="object"):
        write_json_atomic(dest, {"bad": object()})
    assert dest.read_text() == "{}\n"
    assert names(tmp_path) == ["data.json"]


@pytest.mark.parametrize(
    ("path", "side"),
    [("out.csv", "out.csv.json"), ("runs/case2.png", "runs/case2.png.json"), ("data", "data.json")],
)
def test_sidecar_path_appends_json(path: str, side: str) -> None:
    assert sidecar_path(path) == Path(side)
    assert sidecar_path(Path(path)).parent == Path(path).parent


def test_sidecar_records_the_file_and_the_package(tmp_path: Path) -> None:
    target = tmp_path / "case2.csv"
    side = write_sidecar(target, {"command": "simulate", "thrust": np.array([14.0, 21.0])})
    assert side == tmp_path / "case2.csv.json"
    record = json.loads(side.read_text())
    assert record == {
        "file": "case2.csv",
        "package": "uv_casadi",
        "version": uv_casadi.__version__,
        "command": "simulate",
        "thrust": [14.0, 21.0],
    }
    assert names(tmp_path) == ["case2.csv.json"]  # the sidecar only; the target is the caller's


# -- reading CSV tables -------------------------------------------------------------
def test_csv_table_by_columns(tmp_path: Path) -> None:
    path = tmp_path / "thrust.csv"
    path.write_text("# made by hand\n t , f1,f2 \n\n0, 1.5,-2\n  # a comment\n0.5,3e1,4\n")
    table = read_csv_table(path)
    assert list(table) == ["t", "f1", "f2"]  # header order, names stripped
    np.testing.assert_array_equal(table["t"], [0.0, 0.5])
    np.testing.assert_array_equal(table["f1"], [1.5, 30.0])
    np.testing.assert_array_equal(table["f2"], [-2.0, 4.0])
    assert all(col.dtype == np.float64 for col in table.values())


BAD_TABLES = [
    ("", "empty"),
    ("# only a comment\n\n", "empty"),
    ("t,f1,t\n0,1,2\n", "duplicate"),
    ("t,f1\n0,1\n0.5\n", "line 3"),
    ("t,f1\n0,1,2\n", "line 2"),
    ("t,f1\n0,abc\n", "not a number"),
    ("t,f1\n", "no data rows"),
]


@pytest.mark.parametrize(("text", "says"), BAD_TABLES)
def test_bad_tables_name_the_argument_and_the_file(tmp_path: Path, text: str, says: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=says) as info:
        read_csv_table(path, argument="thrust_file")
    assert info.value.argument == "thrust_file"
    assert str(info.value).startswith(f"thrust_file {path}")


@pytest.mark.parametrize("where", ["absent.csv", "."], ids=["missing", "a folder"])
def test_unreadable_file(tmp_path: Path, where: str) -> None:
    path = tmp_path / where
    with pytest.raises(InputError, match="read") as info:
        read_csv_table(path)
    assert info.value.argument == "path"  # the default name of the argument
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("# thrust of case 2\n\nt,f1\n0,1\n0.5\n", 5),
        ("t,f1\n# a note\n0,abc\n", 3),
    ],
)
def test_errors_give_the_line_number_in_the_file(tmp_path: Path, text: str, line: int) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=rf"\bline {line}\b"):
        read_csv_table(path)


class TestOutputPaths:
    """Issue 13: a write never replaces a device, a link or a folder, and leaves no temporary."""

    def test_a_symbolic_link_is_written_through(self, tmp_path: Path) -> None:
        target = tmp_path / "target.csv"
        target.write_text("old\n")
        link = tmp_path / "link.csv"
        link.symlink_to(target)
        write_text_atomic(link, lambda fh: fh.write("new\n"))
        assert link.is_symlink() and target.read_text() == "new\n"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["link.csv", "target.csv"]

    def test_a_fifo_is_refused_in_words(self, tmp_path: Path) -> None:
        fifo = tmp_path / "pipe.csv"
        os.mkfifo(fifo)
        with pytest.raises(InputError) as info:
            write_text_atomic(fifo, lambda fh: fh.write("x\n"))
        assert info.value.argument == "path" and "FIFO" in info.value.detail
        assert stat.S_ISFIFO(fifo.stat().st_mode)  # still a FIFO, nothing written beside it
        assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe.csv"]

    @pytest.mark.parametrize("path", ["/proc/x.csv", "/sys/x.png", "/dev/null", "/dev/shm/x.csv"])
    def test_pseudo_filesystems_are_refused(self, path: str) -> None:
        with pytest.raises(InputError, match="not a place for files"):
            check_output_path(path, argument="--out")

    def test_a_folder_or_a_missing_folder_is_refused(self, tmp_path: Path) -> None:
        (tmp_path / "k.csv.json").mkdir()
        with pytest.raises(InputError, match="is a folder"):
            check_output_path(tmp_path / "k.csv.json")
        with pytest.raises(InputError, match="does not exist"):
            check_output_path(tmp_path / "absent" / "x.csv")
        assert check_output_path(tmp_path / "new.csv") == (tmp_path / "new.csv").resolve()

    def test_sigterm_during_a_write_leaves_no_temporary_file(self, tmp_path: Path) -> None:
        """A long write killed by SIGTERM unwinds as Ctrl-C does: the target is untouched
        and no hidden temporary is left."""
        target = tmp_path / "big.csv"
        target.write_text("kept\n")
        code = (
            "import sys, time\nfrom uv_casadi.files import write_text_atomic\n"
            "def slow(fh):\n"
            "    fh.write('x' * 1000)\n    fh.flush()\n    print('writing', flush=True)\n"
            "    time.sleep(30)\n"
            f"write_text_atomic({str(target)!r}, slow)\n"
        )
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 128 + signal.SIGTERM
        assert target.read_text() == "kept\n"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["big.csv"]

    def test_binary_junk_is_not_a_table(self, tmp_path: Path) -> None:
        junk = tmp_path / "junk.csv"
        junk.write_bytes(b"\xff\xfe\x00\x81binary")
        with pytest.raises(InputError, match="not a text file"):
            read_csv_table(junk)
