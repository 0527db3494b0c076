"""Execute the repository's notebooks into ``docs/notebooks/``, for the site to show their outputs.

``execute_notebooks(sources, folder)`` runs each notebook in its own Python
process (its own Jupyter kernel), two at a time, and writes the executed copy
to ``folder``.  A copy is kept while neither its source nor the package has
changed since it was executed (its ``uv_casadi_docs`` metadata records the
SHA-256 of both), so a rebuild executes only what changed, and the tests
(``tests/integration/test_notebook_outputs.py``) check the very copies the
site shows instead of running the notebooks again.  The kernel starts
without ``MPLBACKEND``, as Jupyter starts it, so the copies hold the figures
a user sees.  A notebook
whose process dies or does not finish within ``wall_timeout`` seconds is
tried once more (Jupyter's messaging can lose a reply on a loaded machine,
and then waits for ever); a second failure raises, and fails the build, as
does a cell that raises, at once.

Each run's time is printed as it ends, and at the end their sum and the wall
time.

``python nbexec.py SOURCE TARGET`` executes one notebook (what each process runs).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from queue import Empty
from typing import Any

CELL_RAISED = 3  # exit code of a run whose notebook raised (not retried)
CELL_TIMEOUT = 600  # s, for one cell (as tests/integration/test_notebook_outputs.py allows)
STAMP = "uv_casadi_docs"
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


PACKAGE = Path(__file__).resolve().parents[2] / "src" / "uv_casadi"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def package_sha256(package: Path = PACKAGE) -> str:
    """One digest of the package's files (names and contents), so that a copy
    executed against an older package is run again."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            digest.update(str(path.relative_to(package)).encode() + b"\0")
            digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def stamp(source: Path) -> dict[str, str]:
    """What an executed copy records of what it ran."""
    return {"source_sha256": _sha256(source), "package_sha256": package_sha256()}


def is_current(source: Path, copy: Path) -> bool:
    """The executed copy ran this very source against this very package."""
    try:
        meta = json.loads(copy.read_text())["metadata"].get(STAMP, {})
    except (OSError, ValueError, KeyError):
        return False
    return bool(meta == stamp(source))


def kernel_environment() -> dict[str, str]:
    """The environment Jupyter gives a kernel: no ``MPLBACKEND`` (CI sets Agg)."""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    env["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"  # no debugger warning on stderr
    return env


def _run_one(source: Path, copy: Path, wall_timeout: float, tries: int) -> float:
    """Execute one notebook (retried as the module docstring says); its run's time (s)."""
    for attempt in range(1, tries + 1):
        start = time.monotonic()
        # its own session, so that a stuck run is ended with its kernel
        proc = subprocess.Popen(
            [sys.executable, __file__, str(source), str(copy)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            env=kernel_environment(),
        )
        try:
            output, _ = proc.communicate(timeout=wall_timeout)
            if proc.returncode == 0:
                seconds = time.monotonic() - start
                print(f"{source.name}: executed in {seconds:.1f} s", flush=True)
                return seconds
            reason = "\n".join(_ANSI.sub("", output).strip().splitlines()[-20:])
            if proc.returncode == CELL_RAISED:  # the notebook's own error: no second try
                raise RuntimeError(f"notebook {source.name}: a cell raised:\n{reason}")
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            reason = f"no result after {wall_timeout:.0f} s"
        if attempt == tries:
            raise RuntimeError(f"notebook {source.name} failed {tries} times; last: {reason}")
        print(f"{source.name}: attempt {attempt} failed ({reason[-200:]}); again", flush=True)
    raise AssertionError("unreachable")


def execute_notebooks(
    sources: list[Path], folder: Path, jobs: int = 2, wall_timeout: float = 1800.0, tries: int = 2
) -> None:
    """Execute every source notebook whose copy in ``folder`` is missing or stale."""
    folder.mkdir(exist_ok=True)
    names = {s.name for s in sources}
    for old in folder.glob("*.ipynb"):
        if old.name not in names:
            old.unlink()
    todo = [s for s in sources if not is_current(s, folder / s.name)]
    if not todo:
        return
    start = time.monotonic()
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_run_one, s, folder / s.name, wall_timeout, tries) for s in todo]
        total = sum(future.result() for future in futures)
    # the sum of the runs' times is what issue 14 bounds (two minutes in CI)
    print(f"{len(todo)} notebook(s): {total:.1f} s in all, {time.monotonic() - start:.1f} s "
          f"of wall time ({jobs} at a time)", flush=True)  # fmt: skip


def _execute(source: Path, copy: Path) -> None:
    import nbformat
    from jupyter_core.utils import ensure_async
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    class Client(NotebookClient):  # type: ignore[misc]
        """Reads the shell and IOPub channels in slices of a second.

        A cell with widgets sends several messages at once, and a wait for the
        next one can then miss it until the cell's timeout (jupyter/nbclient
        issue 312); a wait that starts again each second sees it.
        """

        async def async_start_new_kernel_client(self) -> object:
            kc = await super().async_start_new_kernel_client()
            for channel in (kc.shell_channel, kc.iopub_channel):
                channel.get_msg = _sliced(channel.get_msg)
            return kc

    def _sliced(read: Any) -> Any:
        async def get_msg(timeout: float | None = None) -> object:
            deadline = None if timeout is None else time.monotonic() + timeout
            while True:
                left = 1.0 if deadline is None else deadline - time.monotonic()
                try:
                    return await ensure_async(read(timeout=max(0.0, min(1.0, left))))
                except Empty:
                    if deadline is not None and time.monotonic() >= deadline:
                        raise

        return get_msg

    ran = stamp(source)  # before the run: a file changed meanwhile makes the copy stale
    nb = nbformat.read(source, as_version=4)
    with tempfile.TemporaryDirectory() as cwd:
        client = Client(
            nb,
            timeout=CELL_TIMEOUT,
            kernel_name="python3",
            resources={"metadata": {"path": cwd}},
        )
        try:
            client.execute()
        except (CellExecutionError, CellTimeoutError) as exc:
            print(exc, file=sys.stderr)
            sys.exit(CELL_RAISED)
    nb.metadata[STAMP] = ran
    tmp = copy.with_name(copy.name + ".tmp")
    nbformat.write(nb, tmp)
    os.replace(tmp, copy)


if __name__ == "__main__":
    _execute(Path(sys.argv[1]), Path(sys.argv[2]))
