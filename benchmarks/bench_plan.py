"""Side-by-side speed of the reference manoeuvre, in one run.

The ``restoring`` model at rest at the origin to x = 10, y = 5, z = 2 m, yaw
45 deg, at rest, T = 20 s, 100 intervals, |f| <= 40 N, minimum energy:

* written plainly with CasADi ``Opti`` (multiple shooting, one RK4 step per
  interval of the Euler-angle model, IPOPT, ``expand``, straight-line state
  guess and zero thrust): the baseline;
* this package's :class:`uv_casadi.ocp.Planner` with the same transcription
  (one RK4 step per interval), with IPOPT interpreted (the default) and with
  FATROP on the compiled NLP (``solver="fatrop", compiled=True``), cold and
  re-solved for a new target from a warm start: by the warm-started solver
  (``warm_newton`` off) and by the Newton corrector (the default,
  :mod:`uv_casadi.ocp.corrector`).

The paths are timed in interleaved rounds (the machine is shared and noisy)
and each row is the best of its rounds; ratios are to the plain Opti solve.
The compiled NLP is built into an empty, temporary cache, so the run shows
what the first use ever pays (the compilation) and what later uses pay (a
cache hit).

A second table plans the same manoeuvre for a new vehicle of the same
structure (B: mass and inertias +10 %, thruster 1 at gain 1.05, the centre
of buoyancy 2 cm above the centre of gravity, not 1.5): re-solved by the
planners of the paper's vehicle with B's numbers as NLP parameters
(``solve(..., params=B)``: cold, warm from the paper vehicle's plan, and by
the Newton corrector) against building a planner for B and solving
(interpreted: the NLP's build; compiled: a cache hit, and a new compilation
into an empty cache, which a cache keyed by the numbers would pay for every
vehicle).  Medians of interleaved repeats, with the ratios of building to
re-solving.
Run: ``python benchmarks/bench_plan.py`` (``--quick``: fewer rounds, one
compilation).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from uv_casadi import VehicleParams, build_model
from uv_casadi.ocp import Planner

N, T_END = 100, 20.0
TARGET = np.array([10.0, 5.0, 2.0, 0.0, 0.0, math.radians(45.0)])
NEW_TARGET = np.array([11.0, 4.0, 2.5, 0.0, 0.0, math.radians(40.0)])  # 1.5 m and 5 deg away
NEAR_TARGET = np.array([10.2, 5.1, 2.1, 0.0, 0.0, math.radians(44.0)])  # 0.25 m and 1 deg away


def plain_opti(model: Any) -> tuple[ca.Opti, float]:
    """The reference problem written plainly with Opti; returns (opti, build seconds)."""
    t0 = time.perf_counter()
    opti = ca.Opti()
    x = opti.variable(12, N + 1)
    u = opti.variable(4, N)
    h = T_END / N
    f = model.dynamics
    for k in range(N):
        xk, uk = x[:, k], u[:, k]
        k1 = f(xk, uk)
        k2 = f(xk + h / 2 * k1, uk)
        k3 = f(xk + h / 2 * k2, uk)
        k4 = f(xk + h * k3, uk)
        opti.subject_to(x[:, k + 1] == xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    opti.subject_to(x[:, 0] == np.zeros(12))
    opti.subject_to(x[:, N] == np.concatenate([TARGET, np.zeros(6)]))
    opti.subject_to(opti.bounded(-40, u, 40))
    opti.minimize(h * ca.sumsqr(u))
    s = np.linspace(0, 1, N + 1)
    guess = np.zeros((12, N + 1))
    guess[:6] = np.outer(TARGET, s)
    opti.set_initial(x, guess)
    opti.set_initial(u, 0)
    opts: dict[str, Any] = {
        "expand": True, "print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
    }  # fmt: skip
    opti.solver("ipopt", opts)
    return opti, time.perf_counter() - t0


def interleaved(
    paths: dict[str, Callable[[], tuple[int, float]]], rounds: int
) -> dict[str, tuple[float, int, float]]:
    """Best time, iterations and cost of each path over ``rounds`` interleaved rounds."""
    best: dict[str, tuple[float, int, float]] = {}
    for _ in range(rounds):
        for name, fn in paths.items():
            t0 = time.perf_counter()
            it, cost = fn()
            sec = time.perf_counter() - t0
            if name not in best or sec < best[name][0]:
                best[name] = (sec, it, cost)
    return best


def medians(
    paths: dict[str, Callable[[], tuple[str, float]]], rounds: int
) -> dict[str, tuple[float, str, float]]:
    """Median time, method and cost of each path over ``rounds`` interleaved rounds."""
    times: dict[str, list[float]] = {name: [] for name in paths}
    last: dict[str, tuple[str, float]] = {}
    for _ in range(rounds):
        for name, fn in paths.items():
            t0 = time.perf_counter()
            last[name] = fn()
            times[name].append(time.perf_counter() - t0)
    return {name: (float(np.median(times[name])), *last[name]) for name in paths}


def vehicle_b() -> VehicleParams:
    """The new vehicle: mass and inertias +10 %, thruster 1 at gain 1.05, CB 2 cm above CG."""
    a = VehicleParams()
    return a.replace(mass=1.1 * a.mass, Ixx=1.1 * a.Ixx, Iyy=1.1 * a.Iyy, Izz=1.1 * a.Izz,
                     thrust_gain=(1.05, 1.0, 1.0, 1.0), r_b=(0.0, 0.0, -0.02))  # fmt: skip


def new_vehicle_table(
    planners: dict[str, Planner], no_newton: dict[str, Planner], reference: dict[str, Any],
    rounds: int, compiles: int,
) -> None:  # fmt: skip
    """Re-solving for vehicle B against building (and compiling) a planner for it."""
    b = vehicle_b()
    model_b = build_model(b, terms="restoring", kinematics="euler")
    grid: dict[str, Any] = {"intervals": N, "t_final": T_END, "substeps": 1}

    def build_and_solve(solver: str) -> Callable[[], tuple[str, float]]:
        def run() -> tuple[str, float]:
            compiled: dict[str, Any] = {"solver": "fatrop", "compiled": True}
            compiled = compiled if solver == "fatrop" else {}
            res = Planner(model_b, **grid, **compiled).solve(TARGET)
            assert res.success, res.message
            return res.method, res.cost

        return run

    def re_solve(solver: str, warm: str) -> Callable[[], tuple[str, float]]:
        runner = no_newton[solver] if warm == "solver" else planners[solver]

        def run() -> tuple[str, float]:
            res = runner.solve(TARGET, params=b, warm_start=reference[solver] if warm else None)
            assert res.success, res.message
            return res.method, res.cost

        return run

    def new_compile() -> tuple[str, float]:
        cache = tempfile.mkdtemp(prefix="uv_casadi_bench_cache_")
        previous = os.environ["UV_CASADI_CACHE_DIR"]
        os.environ["UV_CASADI_CACHE_DIR"] = cache  # empty: what a cache by numbers would pay
        try:
            return build_and_solve("fatrop")()
        finally:
            os.environ["UV_CASADI_CACHE_DIR"] = previous
            shutil.rmtree(cache, ignore_errors=True)

    labels = {"ipopt": "IPOPT", "fatrop": "FATROP, compiled"}
    paths: dict[str, Callable[[], tuple[str, float]]] = {}
    for solver, label in labels.items():
        paths[f"{label}: build a planner for B, solve"] = build_and_solve(solver)
        paths[f"{label}: re-solve for B, cold"] = re_solve(solver, "")
        paths[f"{label}: re-solve for B, warm"] = re_solve(solver, "solver")
        paths[f"{label}: re-solve for B, Newton"] = re_solve(solver, "newton")
    table = medians(paths, rounds)
    compile_time = medians({"new compile": new_compile}, compiles)["new compile"]
    print(f"\nnew vehicle B of the same structure (mass, inertias +10 %, gain 1.05, CB 2 cm "
          f"above CG); medians of {rounds} interleaved rounds")  # fmt: skip
    print(f"{'path':48s} {'time (ms)':>10s} {'method':>7s} {'cost (N^2 s)':>13s}")
    rows = list(table.items())
    rows.insert(5, ("FATROP, compiled: new compile for B, solve", compile_time))
    for name, (sec, method, cost) in rows:
        print(f"{name:48s} {sec * 1e3:10.1f} {method:>7s} {cost:13.4f}")
    for solver, label in labels.items():
        build = table[f"{label}: build a planner for B, solve"][0]
        ratios = ", ".join(
            f"{how} {build / table[f'{label}: re-solve for B, {how}'][0]:.0f}x"
            for how in ("cold", "warm", "Newton")
        )
        line = f"{label}: building a planner for B takes longer than re-solving: {ratios}"
        if solver == "fatrop":
            newton = table[f"{label}: re-solve for B, Newton"][0]
            line += (f"; a new compile {compile_time[0] / build:.0f}x the cache hit, "
                     f"{compile_time[0] / newton:.0f}x the Newton re-solve")  # fmt: skip
        print(line)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--quick", action="store_true",
                        help="two rounds and one compilation of the new vehicle's NLP")  # fmt: skip
    args = parser.parse_args(argv)
    rounds = 2 if args.quick else args.rounds
    euler = build_model(terms="restoring", kinematics="euler")

    opti, build_plain = plain_opti(euler)
    first = time.perf_counter()
    opti.solve()
    first_plain = time.perf_counter() - first

    t0 = time.perf_counter()
    ipopt = Planner(euler, intervals=N, t_final=T_END, substeps=1)
    ipopt.build()
    build_ipopt = time.perf_counter() - t0
    empty_cache = tempfile.mkdtemp(prefix="uv_casadi_bench_cache_")
    os.environ["UV_CASADI_CACHE_DIR"] = empty_cache  # the first use ever: it compiles
    t0 = time.perf_counter()
    fatrop = Planner(euler, intervals=N, t_final=T_END, substeps=1, solver="fatrop", compiled=True)
    fatrop.build()
    build_fatrop = time.perf_counter() - t0
    t0 = time.perf_counter()
    again = Planner(euler, intervals=N, t_final=T_END, substeps=1, solver="fatrop", compiled=True)
    again.build()  # the same structure again: the library comes from the disk cache
    load_fatrop = time.perf_counter() - t0
    assert again.compiled_library == fatrop.compiled_library

    # the warm-started solver without the Newton corrector: a planner of its own each
    # (options are fixed at construction; the compiled one loads from the cache)
    no_newton = {
        "ipopt": Planner(euler, intervals=N, t_final=T_END, substeps=1, warm_newton=False),
        "fatrop": Planner(euler, intervals=N, t_final=T_END, substeps=1, solver="fatrop",
                          compiled=True, warm_newton=False),
    }  # fmt: skip
    for planner in no_newton.values():
        planner.build()
    ref = {"ipopt": ipopt.solve(TARGET), "fatrop": fatrop.solve(TARGET)}

    def plain() -> tuple[int, float]:
        sol = opti.solve()
        return int(opti.stats()["iter_count"]), float(sol.value(opti.f))

    def solve(planner: Planner, target: np.ndarray, warm: str) -> Callable[[], tuple[int, float]]:
        runner = no_newton[planner.solver] if warm == "solver" else planner

        def run() -> tuple[int, float]:
            res = runner.solve(target, warm_start=ref[planner.solver] if warm else None)
            assert res.success, res.message
            assert res.method == (warm if warm == "newton" else planner.solver)
            return res.iterations, res.cost

        return run

    paths = {"plain Opti (expand), IPOPT": plain}
    for label, planner in (("IPOPT", ipopt), ("FATROP, compiled", fatrop)):
        paths[f"uv_casadi {label}, cold"] = solve(planner, TARGET, "")
        for which, target in (("new", NEW_TARGET), ("near", NEAR_TARGET)):
            paths[f"uv_casadi {label}, {which} target, cold"] = solve(planner, target, "")
            paths[f"uv_casadi {label}, {which} target, warm"] = solve(planner, target, "solver")
            paths[f"uv_casadi {label}, {which} target, Newton"] = solve(planner, target, "newton")
    best = interleaved(paths, rounds)

    t_plain = best["plain Opti (expand), IPOPT"][0]
    print(f"reference manoeuvre, {N} intervals, one RK4 step each; best of {rounds} "
          "interleaved rounds")  # fmt: skip
    print(f"{'path':48s} {'time (ms)':>10s} {'iter':>5s} {'cost (N^2 s)':>13s} {'vs plain':>9s}")
    for name, (sec, it, cost) in best.items():
        print(f"{name:48s} {sec * 1e3:10.1f} {it:5d} {cost:13.4f} {t_plain / sec:8.2f}x")
    for which in ("new", "near"):
        fastest_cold = min(best[f"uv_casadi {label}, {which} target, cold"][0]
                           for label in ("IPOPT", "FATROP, compiled"))  # fmt: skip
        for label in ("IPOPT", "FATROP, compiled"):
            cold = best[f"uv_casadi {label}, {which} target, cold"][0]
            warm = best[f"uv_casadi {label}, {which} target, warm"][0]
            newton = best[f"uv_casadi {label}, {which} target, Newton"][0]
            print(f"{which} target, {label}: warm-started solver {cold / warm:.2f}x faster than "
                  f"cold, Newton corrector {cold / newton:.2f}x (and {fastest_cold / newton:.2f}x "
                  "faster than the fastest cold solve)")  # fmt: skip
    print(f"first build: plain Opti {build_plain * 1e3:.0f} ms (+ first solve "
          f"{first_plain * 1e3:.0f} ms); uv_casadi IPOPT {build_ipopt * 1e3:.0f} ms; "
          f"uv_casadi FATROP compiled {build_fatrop:.1f} s into an empty cache, the same "
          f"structure again (cache hit) {load_fatrop * 1e3:.0f} ms")  # fmt: skip
    new_vehicle_table({"ipopt": ipopt, "fatrop": fatrop}, no_newton, ref, rounds,
                      1 if args.quick else min(rounds, 3))  # fmt: skip
    shutil.rmtree(empty_cache, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
