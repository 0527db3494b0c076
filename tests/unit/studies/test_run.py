"""run_study: rows equal to each case's own simulate(), the same on every scheduler,
kept when a sweep stops and completed by resuming."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uv_casadi import InputError, VehicleParams, build_model, simulate
from uv_casadi.studies import load_study, open_trajectories, run_study

from .studyfiles import MONTE_CARLO, write

pd = pytest.importorskip("pandas")
pq = pytest.importorskip("pyarrow.parquet")

SAME = 1e-12


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("sweep")


@pytest.fixture(scope="module")
def reference(folder: Path) -> Any:
    """The Monte Carlo study run in this process, chunk after chunk: the rows to match."""
    study = load_study(write(folder, MONTE_CARLO))
    result = run_study(study, folder / "reference.parquet")
    return result.table()


def test_rows_are_each_case_simulated_alone(folder: Path, reference: Any) -> None:
    study = load_study(write(folder, MONTE_CARLO))
    cases = study.cases()
    assert list(reference["case"]) == list(range(study.n_cases))
    assert list(reference.columns[: 1 + len(study.input_columns)]) == ["case", *study.input_columns]
    assert set(reference["status"]) == {"ok"} and set(reference["reason"]) == {""}
    for i in (0, 7, 23):  # each from its own vehicle, built from its vector
        vehicle = VehicleParams.from_vector(cases.p[i])
        model = build_model(vehicle, terms="full")
        own = simulate(model, cases.thrust[i], t_final=1.0, dt=0.01)
        row = reference.iloc[i]
        final = [row[f"final_{n}"] for n in ("x", "y", "z", "phi", "theta", "psi")]
        np.testing.assert_allclose(final, own.final_state[:6], rtol=SAME, atol=SAME)
        assert row["speed"] == pytest.approx(np.linalg.norm(own.final_state[6:9]), abs=SAME)
        assert row["max_pitch"] == pytest.approx(np.max(np.abs(own.state[:, 4])), abs=SAME)
        energy = float(model.energy(model.model_state(own.final_state)))
        assert row["energy"] == pytest.approx(energy, rel=1e-12)
        # effort: sum of f^2 over the 1 s run; distance at least the displacement
        assert row["effort"] == pytest.approx(np.sum(cases.thrust[i] ** 2) * 1.0, rel=1e-12)
        assert row["distance"] >= np.linalg.norm(own.final_state[:3]) - SAME
        np.testing.assert_array_equal(
            [row[c] for c in study.input_columns], [cases.inputs[c][i] for c in study.input_columns]
        )
    meta = pq.read_schema(folder / "reference.parquet").metadata
    assert meta[b"uv_casadi.fingerprint"].decode() == study.fingerprint
    assert not (folder / "reference.parquet.parts").exists()


def test_processes_give_the_same_rows(folder: Path, reference: Any) -> None:
    study = load_study(write(folder, MONTE_CARLO))
    result = run_study(study, folder / "processes.parquet", scheduler="processes", workers=2)
    assert result.scheduler == "processes" and result.n_run == study.n_cases
    pd.testing.assert_frame_equal(result.table(), reference, check_exact=True)


def test_stopped_in_process_then_resumed(folder: Path, reference: Any) -> None:
    study = load_study(write(folder, MONTE_CARLO))
    out = folder / "stopped.parquet"
    seen = []

    def stop_after_two_chunks(done: int, total: int) -> None:
        seen.append(done)
        if done >= 2 * study.chunk:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, out, progress=stop_after_two_chunks)
    parts = sorted((folder / "stopped.parquet.parts").glob("chunk-*.parquet"))
    assert [p.name for p in parts] == ["chunk-000000.parquet", "chunk-000001.parquet"]
    assert not out.exists()
    with pytest.raises(InputError, match="unfinished sweep") as info:
        run_study(study, out)  # without resume: refused, nothing lost
    assert info.value.argument == "resume"
    other = load_study(write(folder, MONTE_CARLO.replace("seed = 7", "seed = 9"), "other.toml"))
    with pytest.raises(InputError, match="another study"):
        run_study(other, out, resume=True)
    result = run_study(study, out, resume=True)
    assert result.n_run == study.n_cases - 2 * study.chunk
    pd.testing.assert_frame_equal(result.table(), reference, check_exact=True)
    again = run_study(study, out, resume=True)  # finished: nothing to run
    assert again.n_run == 0 and again.n_cases == study.n_cases


SLOW = MONTE_CARLO.replace("samples = 24", "samples = 400").replace("chunk = 5", "chunk = 4")
"""100 chunks of 4 cases: some seconds, so that a kill lands part-way."""


def _sweep_command(study: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "uv_casadi", "sweep", str(study), "--out", str(out), "--quiet",
            *extra]  # fmt: skip


def _start_and_stop(study: Path, out: Path, sig: int) -> tuple[int, str]:
    """Start a sweep in another process and send it ``sig`` once 3 chunks are on disk."""
    parts = out.with_name(out.name + ".parts")
    proc = subprocess.Popen(
        _sweep_command(study, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    try:
        while len(list(parts.glob("chunk-*.parquet"))) < 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no chunk written in 120 s"
            time.sleep(0.005)
        proc.send_signal(sig)
        _, err_text = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err_text


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_killed_part_way_and_resumed_equals_uninterrupted(tmp_path: Path, sig: int) -> None:
    path = write(tmp_path, SLOW)
    whole = run_study(load_study(path), tmp_path / "whole.parquet").table()
    out = tmp_path / "killed.parquet"
    code, err = _start_and_stop(path, out, sig)
    if sig == signal.SIGKILL:
        assert code == -signal.SIGKILL
    else:
        assert code == 130 and "interrupted" in err and "Traceback" not in err
    assert not out.exists(), "the sweep finished before the signal: make the study longer"
    kept = sorted(out.with_name(out.name + ".parts").glob("chunk-*.parquet"))
    assert 3 <= len(kept) < 100
    if sig == signal.SIGINT:  # unwound: no temporary file left behind
        assert not list(out.with_name(out.name + ".parts").glob(".*"))
    done = subprocess.run(_sweep_command(path, out, "--resume", "--json"), capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    import json

    report = json.loads(done.stdout)
    assert report["resumed"] >= 3 * 4 and report["run"] + report["resumed"] == 400
    pd.testing.assert_frame_equal(pd.read_parquet(out), whole, check_exact=True)


def test_trajectories_are_each_case_its_own_run(tmp_path: Path) -> None:
    text = MONTE_CARLO.replace('"distance"]', '"distance"]\ntrajectories = true\nevery = 10')
    study = load_study(write(tmp_path, text))
    result = run_study(study, tmp_path / "t.parquet")
    assert result.trajectories == tmp_path / "t.trajectories"
    ds = open_trajectories(tmp_path / "t.parquet")
    assert ds.sizes == {"case": 24, "time": 11}
    np.testing.assert_allclose(ds["time"].values, np.arange(11) * 0.1, atol=1e-12)
    cases = study.cases()
    own = simulate(build_model(VehicleParams.from_vector(cases.p[13]), terms="full"),
                   cases.thrust[13], t_final=1.0, dt=0.01)  # fmt: skip
    np.testing.assert_allclose(ds["theta"].values[13], own.state[::10, 4], rtol=SAME, atol=SAME)
    table = result.table()
    np.testing.assert_array_equal(ds["x"].values[:, -1], table["final_x"].values)
    # a smaller study written over it leaves no chunk of the first beside its own
    smaller = load_study(write(tmp_path, text.replace("samples = 24", "samples = 6"), "s.toml"))
    run_study(smaller, tmp_path / "t.parquet")
    assert open_trajectories(tmp_path / "t.parquet").sizes["case"] == 6


def test_failed_cases_are_rows_and_the_others_go_on(tmp_path: Path) -> None:
    text = """
[study]
model = "restoring"
kinematics = "euler"
t_final = 1.0
thrust = [0, 0, 0, 0]
[vary]
"x0[4]" = { list = [0.0, 1.5707963267948966, 0.2] }
[record]
summary = ["final_pose", "max_pitch"]
"""
    result = run_study(load_study(write(tmp_path, text)), tmp_path / "f.parquet")
    table = result.table()
    assert list(table["status"]) == ["ok", "euler_singularity", "ok"] and result.n_failed == 1
    assert "theta" in table["reason"][1] and table["failure_time"][1] == 0.0
    assert np.isnan(table["final_x"][1]) and np.isfinite(table["final_x"][2])


def test_arguments_are_checked(tmp_path: Path) -> None:
    study = load_study(write(tmp_path, MONTE_CARLO))
    bad: list[tuple[dict[str, Any], str]] = [
        ({"scheduler": "slurm"}, "scheduler"),
        ({"workers": 0}, "workers"),
        ({"resume": "yes"}, "resume"),
        ({"progress": 3}, "progress"),
    ]
    for kwargs, argument in bad:
        with pytest.raises(InputError) as info:
            run_study(study, tmp_path / "a.parquet", **kwargs)
        assert info.value.argument == argument
    with pytest.raises(InputError) as info:
        run_study(study, tmp_path / "no" / "a.parquet")
    assert info.value.argument == "out"


def test_without_the_extra_the_package_imports_and_says_which(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    code = (
        "import sys\n"
        "for m in ('pyarrow', 'dask', 'distributed', 'pandas'): sys.modules[m] = None\n"
        "import uv_casadi, uv_casadi.studies, uv_casadi.cli\n"
        f"s = uv_casadi.studies.load_study({str(write(tmp_path, MONTE_CARLO))!r})\n"
        "try:\n"
        f"    uv_casadi.studies.run_study(s, {str(tmp_path / 'x.parquet')!r})\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    ran = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert ran.returncode == 0, ran.stderr
    assert "needs pyarrow" in ran.stdout and "uv_casadi[cluster]" in ran.stdout


# -- Dask ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as local:
        yield local


def test_dask_local_cluster_gives_the_local_rows(
    folder: Path, reference: Any, cluster: Any
) -> None:
    from dask.distributed import Client

    study = load_study(write(folder, MONTE_CARLO))
    with Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        result = run_study(study, folder / "dask.parquet", scheduler=client)
        assert client.status == "running"  # a client given is left open
    assert result.scheduler == cluster.scheduler_address
    pd.testing.assert_frame_equal(result.table(), reference, check_exact=True)
    # by the scheduler's address, as --scheduler tcp://HOST:PORT
    by_address = run_study(study, folder / "dask2.parquet", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(by_address.table(), reference, check_exact=True)


def test_dask_sweep_stopped_and_resumed_on_threads(
    folder: Path, reference: Any, cluster: Any
) -> None:
    """Chunks finished on Dask are kept; the rest run here: the same rows."""
    study = load_study(write(folder, MONTE_CARLO))
    out = folder / "mixed.parquet"

    def stop(done: int, total: int) -> None:
        if done >= 3 * study.chunk:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, out, scheduler=cluster.scheduler_address, progress=stop)
    assert len(list(out.with_name(out.name + ".parts").glob("chunk-*.parquet"))) >= 3
    result = run_study(study, out, resume=True)
    pd.testing.assert_frame_equal(result.table(), reference, check_exact=True)
    assert os.path.exists(out)


@pytest.mark.slow
def test_dask_worker_killed_mid_sweep_loses_nothing(tmp_path: Path) -> None:
    """A worker process killed (SIGKILL) while tasks run: Dask runs them again elsewhere."""
    distributed = pytest.importorskip("dask.distributed")
    study = load_study(write(tmp_path, SLOW))  # 100 chunks: tasks in flight at the kill
    reference = run_study(study, tmp_path / "threads.parquet").table()
    killed: list[int] = []
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as local,
        distributed.Client(local) as client,
    ):
        client.run(lambda: __import__("uv_casadi.studies.run"))  # workers warm

        def kill_one(done: int, total: int) -> None:
            if 0 < done < total and not killed:
                pids = client.run(os.getpid)
                killed.append(next(iter(pids.values())))
                os.kill(killed[0], signal.SIGKILL)

        result = run_study(study, tmp_path / "worker-killed.parquet", scheduler=client,
                           progress=kill_one)  # fmt: skip
    assert killed
    pd.testing.assert_frame_equal(result.table(), reference, check_exact=True)


def _set_version(version: str) -> str:
    import uv_casadi

    old, uv_casadi.__version__ = uv_casadi.__version__, version
    return old


def test_dask_workers_of_another_version_are_refused(folder: Path, cluster: Any) -> None:
    from dask.distributed import Client

    study = load_study(write(folder, MONTE_CARLO))
    with Client(cluster) as client:
        old = next(iter(client.run(_set_version, "0.0.0-other").values()))
        try:
            with pytest.raises(InputError, match="another uv_casadi") as info:
                run_study(study, folder / "versions.parquet", scheduler=client)
        finally:
            client.run(_set_version, old)
    assert info.value.argument == "scheduler"
    assert not (folder / "versions.parquet").exists()
    assert not (folder / "versions.parquet.parts").exists()  # refused before any file
