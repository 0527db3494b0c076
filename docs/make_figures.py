"""Regenerate the docs' figures: ``python docs/make_figures.py`` (from the repository root).

Writes ``case2_restoring.png`` (the README's), ``case2_compare.png``,
``autopilot.png``, ``plan_obstacle.png`` and the animation
``case2_full.gif``, described in ``docs/figures.md``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from uv_casadi import PAPER_CASES, VehicleParams, build_model, simulate
from uv_casadi.analysis import depth_heading_manoeuvre
from uv_casadi.ocp import Planner
from uv_casadi.plotting import plot_comparison

HERE = Path(__file__).parent


def main() -> None:
    runs = {
        preset: simulate(build_model(terms=preset), PAPER_CASES["case2"], t_final=20.0)
        for preset in ("ideal", "restoring", "full")
    }
    runs["restoring"].plot(HERE / "case2_restoring.png",
                           title="case 2 [14, 21, 33, 22] N, 20 s, restoring model")  # fmt: skip
    plot_comparison(runs, HERE / "case2_compare.png",
                    title="case 2 [14, 21, 33, 22] N, 20 s: ideal, restoring, full")  # fmt: skip
    model = build_model(VehicleParams(thrust_min=-40.0, thrust_max=40.0), terms="full")
    _, traj = depth_heading_manoeuvre(model, 1.0, depth_change=2.0,
                                      heading_change=np.radians(30.0), t_final=40.0)  # fmt: skip
    traj.plot(HERE / "autopilot.png", title="LQR autopilot, full model at 1 m/s: "
              "2 m deeper and 30 deg to starboard, |f| <= 40 N")  # fmt: skip
    target = np.array([10.0, 5.0, 2.0, 0.0, 0.0, np.radians(45.0)])
    rock = [6.7, -0.7, 1.2, 1.5]
    planner = Planner(build_model(terms="restoring"), intervals=50, t_final=20.0, substeps=2,
                      obstacles=1)  # fmt: skip
    plan = planner.solve(target, obstacles=[rock])
    plan.plot(HERE / "plan_obstacle.png", obstacles=[rock], thrust_bounds=(-40, 40),
              title=f"minimum energy around a rock, 20 s, J = {plan.cost:.4g} N^2 s")  # fmt: skip
    start = time.perf_counter()
    anim = runs["full"].animate(HERE / "case2_full.gif", fps=10, speed=2.0,
                                title="case 2, full model, 2x")  # fmt: skip
    print(f"case2_full.gif: {len(anim.frame_index)} frames in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
