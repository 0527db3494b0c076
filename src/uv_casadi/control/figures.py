"""The figure of a controlled run: :func:`plot_control`."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from .loop import ControlResult

__all__ = ["plot_control"]


def plot_control(
    result: ControlResult,
    path: str | os.PathLike[str] | None = None,
    *,
    plan: Any = None,
    period: float | None = None,
) -> Figure:
    """Path, thrusts, estimation error and solve times of a closed-loop run.

    Parameters
    ----------
    result : ControlResult
        From :func:`uv_casadi.control.closed_loop`.
    path : path-like, optional
        Save the figure there (.png, .pdf or .svg, atomically).
    plan : Trajectory or PlanResult, optional
        The open-loop plan (its thrusts re-simulated on the plant, or as
        planned) to draw beside the closed loop.
    period : float, optional
        The control period (s), drawn on the solve-time panel; default the
        run's.

    Returns
    -------
    matplotlib.figure.Figure
        Four panels: the horizontal path (north-east, m) with the target
        and the plan; the commanded thrusts (N) with the controller's
        bounds; the position and attitude estimation errors (m, deg); the
        solve time per step (ms) against the control period, flagged steps
        marked.
    """
    from ..plotting import _new_figure, save_figure

    fig = _new_figure((12.0, 8.0))
    axes = fig.subplots(2, 2)
    ax_path, ax_thr, ax_est, ax_time = axes.ravel()
    truth = result.truth
    ax_path.plot(truth[:, 1], truth[:, 0], color="C0", label="closed loop (true path)")
    if plan is not None:
        traj = getattr(plan, "trajectory", plan)
        ax_path.plot(traj.state[:, 1], traj.state[:, 0], color="0.5", ls="--",
                     label="open-loop plan")  # fmt: skip
    held = result.held_pose[-1]
    ax_path.plot([held[1]], [held[0]], marker="*", ms=14, color="C3", ls="none", label="target")
    ax_path.plot([truth[0, 1]], [truth[0, 0]], marker="o", color="k", ls="none", label="start")
    ax_path.set_xlabel("east (m)")
    ax_path.set_ylabel("north (m)")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.legend(loc="best", fontsize=8)
    ax_path.set_title("path (top view)")

    t = result.t[:-1]
    for i in range(result.thrust.shape[1]):
        ax_thr.step(t, result.thrust[:, i], where="post", lw=1.0, label=f"f{i + 1}")
    lo = np.asarray(result.controller.get("thrust_min", [np.nan]), dtype=float)
    hi = np.asarray(result.controller.get("thrust_max", [np.nan]), dtype=float)
    span = float(np.abs(result.thrust).max(initial=1.0))
    top = 1.15 * max(span, *(abs(b) for b in (lo.min(), hi.max()) if abs(b) < 1.5 * span),
                     0.0)  # fmt: skip
    for bound in (lo.min(), hi.max()):
        if np.isfinite(bound) and abs(bound) <= top:
            ax_thr.axhline(bound, color="k", ls=":", lw=1.0)
    ax_thr.set_ylim(-top, top)
    ax_thr.set_xlabel("t (s)")
    ax_thr.set_ylabel("commanded thrust (N)")
    ax_thr.set_title(f"thrusts (bounds {lo.min():g} / {hi.max():g} N, dotted when in view)")
    ax_thr.legend(loc="upper right", fontsize=8, ncol=5)

    err = result.error()
    ax_est.plot(result.t, np.linalg.norm(err[:, 0:3], axis=1), color="C0",
                label="position (m)")  # fmt: skip
    ax_att = ax_est.twinx()
    from .loop import attitude_error

    att = np.rad2deg(attitude_error(result.estimate[:, 3:6], truth[:, 3:6]))
    ax_att.plot(result.t, att, color="C1", label="attitude (deg)")
    ax_est.set_xlabel("t (s)")
    ax_est.set_ylabel("position error (m)", color="C0")
    ax_att.set_ylabel("attitude error (deg)", color="C1")
    ax_est.set_title("estimation error (estimate - truth)")

    ms = 1e3 * result.solve_time
    ax_time.plot(t, ms, color="C0", lw=1.0, label="solve time")
    flagged = np.array([s != "ok" for s in result.status], dtype=bool)
    if np.any(flagged):
        ax_time.plot(t[flagged], ms[flagged], "x", color="C3", label=f"flagged ({flagged.sum()})")
    per = period if period is not None else float(result.meta.get("period", np.nan))
    if np.isfinite(per):
        ax_time.axhline(1e3 * per, color="k", ls=":", label=f"period {per:g} s")
    ax_time.set_yscale("log")
    ax_time.set_xlabel("t (s)")
    ax_time.set_ylabel("solve time per step (ms)")
    ax_time.set_title("controller time per step")
    ax_time.legend(loc="upper right", fontsize=8)
    fig.set_layout_engine("constrained")
    if path is not None:
        save_figure(fig, path)
    return fig
