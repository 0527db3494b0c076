"""Regenerate the README's figures: ``python docs/make_figures.py`` (from the repository root)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uv_casadi import PAPER_CASES, VehicleParams, build_model, simulate
from uv_casadi.analysis import depth_heading_manoeuvre
from uv_casadi.plotting import plot_comparison

HERE = Path(__file__).parent


def main() -> None:
    runs = {
        preset: simulate(build_model(terms=preset), PAPER_CASES["case2"], t_final=10.0)
        for preset in ("ideal", "restoring", "full")
    }
    plot_comparison(runs, HERE / "case2_compare.png",
                    title="case 2 [14, 21, 33, 22] N, 10 s: ideal, restoring, full")  # fmt: skip
    model = build_model(VehicleParams(thrust_min=-40.0, thrust_max=40.0), terms="full")
    _, traj = depth_heading_manoeuvre(model, 1.0, depth_change=2.0,
                                      heading_change=np.radians(30.0), t_final=40.0)  # fmt: skip
    traj.plot(HERE / "autopilot.png", title="LQR autopilot, full model at 1 m/s: "
              "2 m deeper and 30 deg to starboard, |f| <= 40 N")  # fmt: skip


if __name__ == "__main__":
    main()
