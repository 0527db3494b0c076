"""1000 vehicles of uncertain drag and added mass, the paper's case 2, 2000 steps each (full model).

In one run:

(a) each vehicle as before run-time parameters: its numbers compiled in, so a new
    library per vehicle (timed on a few vehicles, given per vehicle and for 1000);
(b) ``build_model`` + ``simulate`` in a loop, on the run-time parameters;
(c) ``simulate_batch``, every core.

Then the cost per case-step of (c) against the single-core cost per step of
one compiled rollout divided by the number of cores.

Run: ``python benchmarks/bench_batch.py`` (``--quick``: 200 vehicles).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from uv_casadi import VehicleParams, build_model, simulate
from uv_casadi.simulation import Rollout, make_step, simulate_batch
from uv_casadi.simulation.compiled import compile_rollout

CASE2 = np.array([14.0, 21.0, 33.0, 22.0])
N_STEPS, DT = 2000, 0.01


def vehicles(n: int) -> list[VehicleParams]:
    rng = np.random.default_rng(0)
    base = VehicleParams()
    am = base.added_mass_diagonal
    return [
        base.replace(cd_axial=float(rng.normal(0.3, 0.03)),
                     added_mass=tuple(float(a) for a in am * rng.uniform(0.9, 1.1, 6)))
        for _ in range(n)
    ]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 vehicles, 2 compiles")
    args = parser.parse_args(argv)
    n_vehicles, n_compiles = (200, 2) if args.quick else (1000, 3)
    params = vehicles(n_vehicles)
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

    t0 = time.perf_counter()
    batch = simulate_batch(warm, CASE2, params=params, t_final=N_STEPS * DT, dt=DT)
    t_batch = time.perf_counter() - t0
    assert all(s == "ok" for s in batch.status)
    dev = float(np.max(np.abs(batch.state[:, -1] - np.array(loop_final))))

    roll = Rollout(warm, compiled=True)
    x0 = warm.model_state(np.zeros(12))
    single = min(
        (lambda t: (roll.run(x0, thrust, DT), time.perf_counter() - t)[1])(time.perf_counter())
        for _ in range(20)
    )
    per_step_single = single / N_STEPS
    per_case_step = t_batch / (n_vehicles * N_STEPS)

    print(
        f"{n_vehicles} vehicles, full model, case 2, {N_STEPS} steps of {DT} s each; {cores} cores"
    )
    print(f"{'path':52s} {'total (s)':>10s} {'per vehicle (ms)':>17s} {'vs (a)':>8s}")
    total_a = per_compiled * n_vehicles
    rows = [
        (f"(a) numbers compiled in (timed on {n_compiles}, x{n_vehicles})", total_a),
        ("(b) build_model + simulate in a loop, run-time p", t_loop),
        ("(c) simulate_batch", t_batch),
    ]
    for name, total in rows:
        print(f"{name:52s} {total:10.3f} {total / n_vehicles * 1e3:17.3f} {total_a / total:7.0f}x")
    print(f"batch against the loop: {t_loop / t_batch:.1f}x; final states agree to {dev:.1e}")
    ideal = per_step_single / cores
    print(f"cost per case-step: batch {per_case_step * 1e9:.0f} ns, one rollout on one core "
          f"{per_step_single * 1e9:.0f} ns, divided by {cores} cores {ideal * 1e9:.0f} ns: "
          f"ratio {per_case_step / ideal:.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
