"""1000 vehicles of uncertain drag and added mass, the paper's case 2, 2000 steps each (full model);
then a sweep of 10^5 cases through Dask on a local cluster.

Part 1, in one run:

(a) each vehicle as before run-time parameters: its numbers compiled in, so a new
    library per vehicle (timed on a few vehicles, given per vehicle and for 1000);
(b) ``build_model`` + ``simulate`` in a loop, on the run-time parameters;
(c) ``simulate_batch`` on the vehicles' parameter vectors (as a study draws them),
    every core; (c') the same given a list of 1000 ``VehicleParams``.

Then the cost per case-step of (c) against the single-core cost per step of one
compiled rollout (100 in a row, sustained, as the batch runs) divided by the
number of cores, and of (c) on one thread against the same rollout (what the
batch adds per case); and the batch's compiled loop alone on one thread (one
``run_batch`` call for the 1000 cases) in the library ``simulate_batch`` uses, its
cases side by side in vectors, against the same loop in the scalar library
(``compile_rollout(..., batch=False)``), one case after another; medians of 3
interleaved rounds.

Part 2 (``--dask-cases``, default 10^5): one study of that many cases (the same
uncertain numbers, 100 steps each) run by ``run_study`` in this process on every
core, and on a ``dask.distributed.LocalCluster`` of one single-threaded worker
process per core; the overhead per case is the wall time beyond the compute time
of the same chunks (``simulate_batch`` on one thread, summed, divided by the cores),
and the CPU time beyond the compute's (this process's, and on Dask the workers'
too, each asked for its ``time.process_time``): on a shared machine the wall time
counts the other jobs, the CPU time does not.

Part 3: the CPU time per case of the study's path (``run_chunk``) on one thread
against the batch's compiled loop alone, for cases of 100 and of 2000 steps (see
``part3``).

``--before REV`` (a git revision of this repository): parts 1 and 3 also time
``simulate_batch`` as it was at REV (its ``simulation/batch.py`` loaded beside the
current one, on the current compiled loop), interleaved with the current one in
the same rounds, wall and CPU time, and check that both give the same states.

Run: ``python benchmarks/bench_batch.py`` (``--quick``: 200 vehicles and 10^4 Dask
cases; ``--skip batch|overhead|dask``, repeatable, leaves a part out).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from uv_casadi import VehicleParams, build_model, simulate
from uv_casadi.model import parameter_layout
from uv_casadi.simulation import Rollout, make_step, simulate_batch
from uv_casadi.simulation.compiled import compile_rollout
from uv_casadi.simulation.integrators import numbers_step, step_variants

CASE2 = np.array([14.0, 21.0, 33.0, 22.0])
N_STEPS, DT = 2000, 0.01
LAYOUT = parameter_layout(4)


def vehicle_rows(n: int, seed: int = 0) -> np.ndarray:
    """Parameter vectors: cd_axial ~ N(0.3, 0.03), each added mass x U(0.9, 1.1)."""
    rng = np.random.default_rng(seed)
    base = VehicleParams().to_vector()
    rows = np.tile(base, (n, 1))
    rows[:, LAYOUT.index("hydrodynamics.cd_axial")] = rng.normal(0.3, 0.03, n)
    am = LAYOUT.entry("hydrodynamics.added_mass").slice
    rows[:, am] = base[am] * rng.uniform(0.9, 1.1, (n, 6))
    return rows


def batch_at(rev: str) -> Callable[..., Any]:
    """``simulate_batch`` as it was at git revision ``rev`` of this repository: its
    ``simulation/batch.py`` loaded as a module beside the current one (it imports the
    current package: the current compiled loop, validation and the rest)."""
    root = Path(__file__).resolve().parents[1]
    text = subprocess.run(
        ["git", "-C", str(root), "show", f"{rev}:src/uv_casadi/simulation/batch.py"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    name = "uv_casadi.simulation._batch_before"
    spec = importlib.util.spec_from_loader(name, loader=None)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "uv_casadi.simulation"
    sys.modules[name] = module  # dataclasses look their module up
    exec(compile(text, f"{rev}:src/uv_casadi/simulation/batch.py", "exec"), module.__dict__)
    fn: Callable[..., Any] = module.simulate_batch
    return fn


def part1(n_vehicles: int, n_compiles: int, before: str | None = None) -> None:
    rows = vehicle_rows(n_vehicles)
    params = [VehicleParams.from_vector(r) for r in rows]
    thrust = np.tile(CASE2, (N_STEPS, 1))
    cores = os.cpu_count() or 1
    warm = build_model(params[0], terms="full")
    simulate(warm, CASE2, t_final=N_STEPS * DT, dt=DT)  # the structure and its library, once

    saved = os.environ.get("UV_CASADI_CACHE_DIR")
    t0 = time.perf_counter()
    for v in params[:n_compiles]:
        with tempfile.TemporaryDirectory() as tmp:
            os.environ["UV_CASADI_CACHE_DIR"] = tmp
            model = build_model(v, terms="full")
            kernel = compile_rollout(make_step(model), model.to_euler_state)
            kernel(model.model_state(np.zeros(12)), thrust, DT)
    per_compiled = (time.perf_counter() - t0) / n_compiles
    if saved is None:
        os.environ.pop("UV_CASADI_CACHE_DIR", None)
    else:
        os.environ["UV_CASADI_CACHE_DIR"] = saved

    t0 = time.perf_counter()
    loop_final = [
        simulate(build_model(v, terms="full"), CASE2, t_final=N_STEPS * DT, dt=DT).final_state
        for v in params
    ]
    t_loop = time.perf_counter() - t0

    roll = Rollout(warm, compiled=True)
    x0 = warm.model_state(np.zeros(12))
    # the batch's loop alone, one thread: the batch library (cases side by side) and the
    # scalar one (one case after another), on the same numbers
    current_at = warm.parametric.derived.slice_of("current").start
    scalar = compile_rollout(numbers_step(warm), warm.to_euler_state, current_at,
                             step_variants(warm))  # fmt: skip
    numbers = np.ascontiguousarray(warm.parametric.derive_numbers.map(n_vehicles)(rows.T).full().T)
    loops: dict[str, list[float]] = {"vector": [], "scalar": []}
    loop_states: dict[str, np.ndarray] = {}

    def loop(label: str, kernel: Any) -> None:
        out = np.empty((n_vehicles, N_STEPS + 1, 12))
        t = time.perf_counter()
        kernel.run_batch(x0[None, :], thrust[None], DT, numbers, out, wrap_angles=True)
        loops[label].append(time.perf_counter() - t)
        loop_states[label] = out[:, -1].copy()

    cpu: dict[str, list[float]] = {"batch": [], "single": []}

    def single(repeats: int = 100) -> float:
        """One rollout's time, sustained: ``repeats`` in a row, divided."""
        t, c = time.perf_counter(), time.process_time()
        for _ in range(repeats):
            roll.run(x0, thrust, DT)
        cpu["single"].append((time.process_time() - c) / repeats)
        return (time.perf_counter() - t) / repeats

    # interleaved: batch (all cores), batch (one thread), [the same at --before], 100
    # rollouts in a row; 3 rounds
    old = None if before is None else batch_at(before)
    batch_s, batch1_s, single_s = [], [], []
    runs: dict[str, tuple[list[float], list[float]]] = {}  # wall, CPU of each variant

    def timed(label: str, fn: Callable[..., Any], workers: int | None) -> Any:
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn(warm, CASE2, params=rows, t_final=N_STEPS * DT, dt=DT, workers=workers)
        wall, cpu_s = runs.setdefault(label, ([], []))
        wall.append(time.perf_counter() - t0)
        cpu_s.append(time.process_time() - c0)
        return out

    for _ in range(3):
        batch = timed("now, all cores", simulate_batch, None)
        batch_s.append(runs["now, all cores"][0][-1])
        cpu["batch"].append(runs["now, all cores"][1][-1])
        timed("now, one thread", simulate_batch, 1)
        batch1_s.append(runs["now, one thread"][0][-1])
        if old is not None:
            was = timed(f"at {before}, all cores", old, None)
            timed(f"at {before}, one thread", old, 1)
        single_s.append(single())
        loop("vector", roll.kernel)
        loop("scalar", scalar)
    t0 = time.perf_counter()
    from_params = simulate_batch(warm, CASE2, params=params, t_final=N_STEPS * DT, dt=DT)
    t_from_params = time.perf_counter() - t0
    assert all(s == "ok" for s in batch.status)
    dev = float(np.max(np.abs(batch.state[:, -1] - np.array(loop_final))))
    dev_p = float(np.max(np.abs(from_params.state[:, -1] - batch.state[:, -1])))

    t_batch = statistics.median(batch_s)
    t_batch1 = statistics.median(batch1_s)
    per_step_single = statistics.median(single_s) / N_STEPS
    per_case_step = t_batch / (n_vehicles * N_STEPS)
    per_case_step1 = t_batch1 / (n_vehicles * N_STEPS)

    print(
        f"{n_vehicles} vehicles, full model, case 2, {N_STEPS} steps of {DT} s each; {cores} cores"
    )
    print(f"{'path':56s} {'total (s)':>10s} {'per vehicle (ms)':>17s} {'vs (a)':>8s}")
    total_a = per_compiled * n_vehicles
    table = [
        (f"(a) numbers compiled in (timed on {n_compiles}, x{n_vehicles})", total_a),
        ("(b) build_model + simulate in a loop, run-time p", t_loop),
        ("(c) simulate_batch, parameter vectors (median of 3)", t_batch),
        ("(c') simulate_batch, a list of VehicleParams", t_from_params),
    ]
    for name, total in table:
        print(f"{name:56s} {total:10.3f} {total / n_vehicles * 1e3:17.3f} {total_a / total:7.0f}x")
    print(f"batch against the loop: {t_loop / t_batch:.1f}x; final states agree with the loop "
          f"to {dev:.1e}, (c') with (c) to {dev_p:.1e}")  # fmt: skip
    ideal = per_step_single / cores
    print(f"cost per case-step: batch {per_case_step * 1e9:.0f} ns, one rollout on one core "
          f"{per_step_single * 1e9:.0f} ns, divided by {cores} cores {ideal * 1e9:.0f} ns: "
          f"ratio {per_case_step / ideal:.2f}")  # fmt: skip
    print(f"batch on one thread {per_case_step1 * 1e9:.0f} ns per case-step: "
          f"{per_case_step1 / per_step_single:.2f}x one rollout; threads' speed-up "
          f"{t_batch1 / t_batch:.2f} on {cores} cores")  # fmt: skip
    cpu_ratio = (
        statistics.median(cpu["batch"])
        / (n_vehicles * N_STEPS)
        / statistics.median(cpu["single"])
        * N_STEPS
    )
    print(f"CPU time (all threads) per case-step of the batch: {cpu_ratio:.2f}x one rollout's; "
          f"load average {os.getloadavg()[0]:.1f} on {cores} cores")  # fmt: skip
    vec, sca = (statistics.median(loops[k]) / (n_vehicles * N_STEPS) for k in ("vector", "scalar"))
    loop_dev = float(np.max(np.abs(loop_states["vector"] - loop_states["scalar"])))
    print(f"the batch's loop alone, one thread: {vec * 1e9:.0f} ns per case-step, cases side by "
          f"side; {sca * 1e9:.0f} ns one by one (the scalar library): {vec / sca:.2f}x; final "
          f"states agree to {loop_dev:.1e}")  # fmt: skip
    print(f"(repeats: batch {', '.join(f'{t:.3f}' for t in batch_s)} s; one thread "
          f"{', '.join(f'{t:.3f}' for t in batch1_s)} s; rollout "
          f"{', '.join(f'{t * 1e3:.3f}' for t in single_s)} ms; loop alone "
          f"{', '.join(f'{t:.3f}' for t in loops['vector'])} s side by side, "
          f"{', '.join(f'{t:.3f}' for t in loops['scalar'])} s one by one)")  # fmt: skip
    if old is None:
        return
    same = float(np.nanmax(np.abs(was.state - batch.state)))
    statuses = was.status == batch.status
    print(
        f"\nsimulate_batch now and at {before}, interleaved in the rounds above (median of 3; "
        f"ratios to one rollout's step, alone on one core, divided by the threads' cores)"
    )
    print(f"{'simulate_batch':24s} {'wall (s)':>9s} {'CPU (s)':>8s} {'wall/ideal':>11s} "
          f"{'CPU/ideal':>10s} {'vs (a)':>7s}  wall repeats (s)")  # fmt: skip
    for label, (wall, cpu_s) in runs.items():
        w, c = statistics.median(wall), statistics.median(cpu_s)
        on = 1 if label.endswith("one thread") else cores
        ideal_s = per_step_single * n_vehicles * N_STEPS / on
        cpu_ideal = statistics.median(cpu["single"]) * n_vehicles
        print(f"{label:24s} {w:9.3f} {c:8.3f} {w / ideal_s:11.2f} {c / cpu_ideal:10.2f} "
              f"{total_a / w:6.0f}x  {', '.join(f'{t:.3f}' for t in wall)}")  # fmt: skip
    print(f"states now and at {before} differ by at most {same:.1e}; statuses equal: {statuses}")


DASK_STUDY = """
[study]
model = "full"
seed = 1
samples = {n}
t_final = 1.0
dt = 0.01
thrust = "case2"
chunk = {chunk}
[vary]
"hydrodynamics.cd_axial" = {{ normal = [0.3, 0.03] }}
"hydrodynamics.added_mass" = {{ uniform = [0.9, 1.1], relative = true }}
[record]
summary = ["final_pose", "speed"]
"""


def part2(n_cases: int, chunk: int) -> None:
    import pandas as pd
    from dask.distributed import Client, LocalCluster

    from uv_casadi.studies import load_study, run_study

    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / "study.toml"
        path.write_text(DASK_STUDY.format(n=n_cases, chunk=chunk), encoding="utf-8")
        t0 = time.perf_counter()
        study = load_study(path)
        t_load = time.perf_counter() - t0
        cases = study.cases()
        model = study.build_model()
        simulate(model, CASE2, t_final=1.0)  # compiled once, before any timing

        # the compute: simulate_batch of every chunk on one thread, in this process, as
        # run_chunk calls it (the thrust and x0 every case shares, once)
        t_compute = c_compute = 0.0
        for k in range(study.n_chunks):
            s = slice(k * chunk, min((k + 1) * chunk, n_cases))
            t0, c0 = time.perf_counter(), time.process_time()
            simulate_batch(model, CASE2, params=cases.p[s], t_final=1.0, dt=0.01, workers=1)
            t_compute += time.perf_counter() - t0
            c_compute += time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        local = run_study(study, folder / "threads.parquet")
        t_threads, c_threads = time.perf_counter() - t0, time.process_time() - c0

        with (
            LocalCluster(
                n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=":0"
            ) as cluster,
            Client(cluster) as client,
        ):
            # warm the workers (imports, the compiled library from the cache)
            client.run(lambda: __import__("uv_casadi.studies.run"))
            warm = folder / "warm.toml"
            warm.write_text(DASK_STUDY.format(n=2 * chunk, chunk=chunk), encoding="utf-8")
            run_study(load_study(warm), folder / "warm.parquet", scheduler=client)
            w0 = client.run(time.process_time)  # each worker process's CPU time
            t0, c0 = time.perf_counter(), time.process_time()
            on_dask = run_study(study, folder / "dask.parquet", scheduler=client)
            t_dask, c_here = time.perf_counter() - t0, time.process_time() - c0
            w1 = client.run(time.process_time)
            c_workers = sum(w1[w] - w0[w] for w in w0)
        same = pd.read_parquet(local.path).equals(pd.read_parquet(on_dask.path))

    ideal = t_compute / cores
    print(f"\n{n_cases} cases (full model, case 2, 100 steps each), chunks of {chunk} "
          f"({study.n_chunks} tasks); {cores} cores")  # fmt: skip
    print(f"{'path':58s} {'wall (s)':>9s} {'per case (us)':>14s} {'CPU (s)':>8s} "
          f"{'CPU/case (us)':>14s}")  # fmt: skip
    lines = [
        ("load_study (draws and checks every case)", t_load, None),
        ("compute: simulate_batch of each chunk, one thread, summed", t_compute, c_compute),
        (f"  the same divided by {cores} cores (the ideal wall time)", ideal, None),
        ("run_study in this process (threads)", t_threads, c_threads),
        (f"run_study on a LocalCluster ({cores} worker processes)", t_dask, c_here + c_workers),
    ]
    for name, t, c in lines:
        cpu = "" if c is None else f"{c:8.2f} {c / n_cases * 1e6:14.1f}"
        print(f"{name:58s} {t:9.2f} {t / n_cases * 1e6:14.1f} {cpu}")
    print(f"overhead per case beyond the ideal: threads {(t_threads - ideal) / n_cases * 1e6:.1f} "
          f"us, Dask {(t_dask - ideal) / n_cases * 1e6:.1f} us; Dask beyond threads "
          f"{(t_dask - t_threads) / n_cases * 1e6:.1f} us, beyond one thread's compute "
          f"{(t_dask - t_compute) / n_cases * 1e6:.1f} us (wall)")  # fmt: skip
    print(f"CPU per case beyond the compute: threads {(c_threads - c_compute) / n_cases * 1e6:.1f}"
          f" us; Dask {(c_here + c_workers - c_compute) / n_cases * 1e6:.1f} us (its workers "
          f"{(c_workers - c_compute) / n_cases * 1e6:.1f} us, this process, with the client, "
          f"the scheduler and the writing, {c_here / n_cases * 1e6:.1f} us)")  # fmt: skip
    print(f"Dask rows equal the local rows: {same}; load average {os.getloadavg()[0]:.1f}")


def part3(steps: int, n_cases: int, rounds: int = 5, before: str | None = None) -> None:
    """CPU per case of the study's path on one thread, against the compiled loop alone.

    One chunk of ``n_cases`` cases (the Dask study's uncertain numbers, case 2,
    ``steps`` steps), timed in interleaved rounds with ``time.process_time``
    (CPU time of this process: what other jobs on the machine take does not count):

    - the batch's compiled loop alone: one ``run_batch`` call for the chunk, its cases
      side by side (the floor);
    - the compiled loop one call per case with its numbers (the scalar loop);
    - ``simulate_batch`` given every case's thrust and x0 as rows ((B, 4), (B, 12)),
      and given the shared thrust and x0 once;
    - ``run_chunk``, the study's path (the batch, the outcomes, the chunk's table),
      as before commit 4782543 (thrust and x0 as rows) and now (a thrust or x0 that
      every case of the chunk shares passed once).
    """
    from uv_casadi.studies import load_study
    from uv_casadi.studies.run import ChunkTask, run_chunk

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        text = DASK_STUDY.format(n=n_cases, chunk=n_cases)
        path.write_text(text.replace("t_final = 1.0", f"t_final = {steps * 0.01:g}"))
        study = load_study(path)
    cases = study.cases()
    model = study.build_model()
    t_final = study.t_final
    task = ChunkTask(
        index=0, start=0, terms=study.terms, kinematics=study.kinematics, params=study.params,
        t_final=t_final, dt=0.01, p=cases.p, thrust=cases.thrust, x0=cases.x0,
        inputs=cases.inputs, record=study.record, workers=1,
    )  # fmt: skip
    run_chunk(task)  # compiled and warm
    kernel = Rollout(model, compiled=True).kernel
    numbers = np.ascontiguousarray(model.parametric.derive_numbers.map(n_cases)(cases.p.T).full().T)
    start = model.model_state(np.zeros(12))
    profile = np.tile(CASE2, (steps, 1))

    def floor() -> None:
        out = np.empty((n_cases, steps + 1, 12))
        kernel.run_batch(start[None, :], profile[None], 0.01, numbers, out, wrap_angles=True)

    def per_case() -> None:
        for i in range(n_cases):
            kernel(start, profile, 0.01, numbers[i])

    def rows() -> None:
        simulate_batch(model, cases.thrust, x0=cases.x0, params=cases.p, t_final=t_final,
                       dt=0.01, workers=1)  # fmt: skip

    def shared() -> None:
        simulate_batch(model, CASE2, params=cases.p, t_final=t_final, dt=0.01, workers=1)

    def chunk_before() -> None:
        """run_chunk as before 4782543: every case's thrust and x0 as rows."""
        from uv_casadi.studies import run as study_run

        now = study_run._shared
        study_run._shared = lambda rows: rows
        try:
            run_chunk(task)
        finally:
            study_run._shared = now

    paths: dict[str, Callable[[], Any]] = {
        "batch's compiled loop alone (run_batch)": floor,
        "compiled loop, one call per case": per_case,
        "simulate_batch, thrust and x0 as rows": rows,
        "simulate_batch, shared thrust and x0 once": shared,
    }
    if before is not None:
        old = batch_at(before)

        def shared_before() -> None:
            old(model, CASE2, params=cases.p, t_final=t_final, dt=0.01, workers=1)

        paths[f"simulate_batch at {before}, shared once"] = shared_before
    paths |= {
        "run_chunk, thrust and x0 as rows (before)": chunk_before,
        "run_chunk, shared thrust and x0 once (now)": lambda: run_chunk(task),
    }
    cpu: dict[str, list[float]] = {name: [] for name in paths}
    for _ in range(rounds):
        for name, run in paths.items():
            c = time.process_time()
            run()
            cpu[name].append((time.process_time() - c) / n_cases)
    base = statistics.median(cpu["batch's compiled loop alone (run_batch)"])
    print(f"\nOne chunk of {n_cases} cases, {steps} steps each, one thread: CPU per case, "
          f"median of {rounds} interleaved rounds")  # fmt: skip
    print(f"{'path':52s} {'CPU/case (us)':>14s} {'beyond the loop':>16s}  spread (us)")
    for name, values in cpu.items():
        m = statistics.median(values)
        print(f"{name:52s} {m * 1e6:14.1f} {(m - base) * 1e6:13.1f} us  "
              f"{min(values) * 1e6:.1f} .. {max(values) * 1e6:.1f}")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.1f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 vehicles, 10^4 Dask cases")
    parser.add_argument("--dask-cases", type=int, help="cases of the Dask sweep (default 10^5)")
    parser.add_argument("--chunk", type=int, default=1000, help="cases per Dask task")
    parser.add_argument("--skip", choices=("batch", "dask", "overhead"), action="append",
                        default=[], help="leave a part out (repeatable)")  # fmt: skip
    parser.add_argument("--before", metavar="REV",
                        help="also time simulate_batch as at this git revision")  # fmt: skip
    args = parser.parse_args(argv)
    n_vehicles, n_compiles = (200, 2) if args.quick else (1000, 3)
    n_dask = args.dask_cases or (10_000 if args.quick else 100_000)
    if "batch" not in args.skip:
        part1(n_vehicles, n_compiles, args.before)
    if "overhead" not in args.skip:
        part3(100, 1000, before=args.before)
        part3(N_STEPS, 100 if args.quick else 200, before=args.before)
    if "dask" not in args.skip:
        part2(n_dask, args.chunk)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
