"""Figures of trajectories (matplotlib, headless-safe).

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot
state, no display needed); they show inline in Jupyter and save atomically
to PNG.  Angles are plotted in degrees; everything else in SI units.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .files import atomic_path
from .model.kinematics import rotation_matrices

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .closedloop.result import ClosedLoopResult
    from .simulation.results import Trajectory

__all__ = [
    "plot_comparison",
    "plot_estimate",
    "plot_plan",
    "plot_trajectory",
    "rotation_matrices",
    "save_figure",
]


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 110) -> None:
    """Save a figure atomically (whole or not at all), in the format its suffix names.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like
        ``*.png``, ``*.pdf`` or ``*.svg`` (in any case: ``.PDF`` is PDF).
    dpi : int, optional
        Resolution of a PNG (and of any raster part of a PDF or SVG).

    Raises
    ------
    InputError
        ``path``: another suffix, or none (nothing is written).
    """
    from pathlib import Path

    from .errors import InputError

    formats = {".png": "png", ".pdf": "pdf", ".svg": "svg"}
    suffix = Path(path).suffix
    fmt = formats.get(suffix.lower())
    if fmt is None:
        raise InputError(
            "path",
            f"{path}: the suffix names the figure's format: .png, .pdf or .svg, got "
            + (repr(suffix) if suffix else "none"),
        )
    with atomic_path(path, suffix=suffix) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)


def _new_figure(figsize: tuple[float, float]) -> Figure:
    from matplotlib.figure import Figure

    _show_figures_in_ipython()
    return Figure(figsize=figsize, layout="constrained")


def _show_figures_in_ipython() -> None:
    """In an IPython kernel, have figures displayed as images, as pyplot's inline backend does.

    IPython draws a :class:`~matplotlib.figure.Figure` (a cell's last value, or
    ``display(fig)``) only through the image formatters that the inline backend
    registers when pyplot loads it (or after ``%matplotlib inline``).  Figures
    built without pyplot would show as ``<Figure size ... with 6 Axes>``, so the
    same formatter is registered here: ``print_figure``, in the formats and with
    the arguments of the ``InlineBackend`` configuration (PNG, tight bounding
    box by default).  Nothing happens outside IPython (IPython is never
    imported), nor when a formatter for figures is already there (the user's
    ``%matplotlib inline`` or ``%config InlineBackend.figure_formats`` win).
    The figures stay out of pyplot, so pyplot's own display (``flush_figures``)
    never draws them a second time.
    """
    import sys

    if "IPython" not in sys.modules:  # a script, the CLI: nothing to do
        return
    from IPython import get_ipython

    shell = get_ipython()
    formatters = getattr(getattr(shell, "display_formatter", None), "formatters", None)
    if not formatters:
        return
    from matplotlib.figure import Figure

    if any(Figure in f.type_printers for f in formatters.values()):
        return
    formats: Any = {"png"}
    kwargs: dict[str, Any] = {"bbox_inches": "tight"}
    try:
        from matplotlib_inline.config import InlineBackend
    except ImportError:  # pragma: no cover - ipykernel depends on it
        pass
    else:
        config = InlineBackend.instance(parent=shell)
        formats, kwargs = set(config.figure_formats), dict(config.print_figure_kwargs)
    # what IPython's select_figure_formats does, without its matplotlib.get_backend()
    # (which may import pyplot to resolve the backend)
    from functools import partial

    from IPython.core.pylabtools import print_figure, retina_figure

    printers = {
        "png": ("image/png", partial(print_figure, fmt="png", base64=True, **kwargs)),
        "retina": ("image/png", partial(retina_figure, base64=True, **kwargs)),
        "jpeg": ("image/jpeg", partial(print_figure, fmt="jpg", base64=True, **kwargs)),
        "svg": ("image/svg+xml", partial(print_figure, fmt="svg", **kwargs)),
        "pdf": ("application/pdf", partial(print_figure, fmt="pdf", base64=True, **kwargs)),
    }
    aliases = {"png2x": "retina", "jpg": "jpeg"}
    for fmt in sorted({aliases.get(f, f) for f in formats} & printers.keys()) or ["png"]:
        mime, printer = printers[fmt]
        if mime in formatters:
            formatters[mime].for_type(Figure, printer)


def _layout() -> tuple[Figure, Any, list[Axes]]:
    """The common layout: the 3-D path on the left, five time series sharing t on the right."""
    fig = _new_figure((13.0, 8.0))
    grid = fig.add_gridspec(5, 2, width_ratios=(1.25, 1.0))
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    axes = [fig.add_subplot(grid[i, 1]) for i in range(5)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    return fig, ax3, axes


def _draw_path_3d(
    ax: Any,
    traj: Trajectory,
    *,
    color: str | None = None,
    label: str | None = None,
    frames: int = 8,
    vehicle_length: float = 1.2,
    scale: float | None = None,
) -> None:
    pos = traj.position
    (line,) = ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], color=color, lw=1.6, label=label)
    ax.scatter(*pos[0], color=line.get_color(), marker="o", s=18)
    ax.scatter(*pos[-1], color=line.get_color(), marker="s", s=18)
    if frames <= 0 or len(traj) < 2:
        return
    if scale is None:
        scale = _frame_scale(pos, vehicle_length)
    idx = np.unique(np.linspace(0, len(traj) - 1, frames + 1).round().astype(int))
    rots = rotation_matrices(traj.state[idx, 3:6])
    for k, rot in zip(idx, rots, strict=True):
        c = pos[k]
        nose, tail = c + 0.5 * scale * rot[:, 0], c - 0.5 * scale * rot[:, 0]
        ax.plot(*np.column_stack([tail, nose]), color="0.25", lw=3.0, solid_capstyle="round")
        for axis, col in ((0, "tab:red"), (1, "tab:green"), (2, "tab:blue")):
            tip = c + 0.45 * scale * rot[:, axis]
            ax.plot(*np.column_stack([c, tip]), color=col, lw=1.2)


def _frame_scale(pos: np.ndarray, vehicle_length: float) -> float:
    extent = float(np.max(np.ptp(pos, axis=0))) if len(pos) > 1 else 0.0
    return max(vehicle_length, 0.08 * extent)


def _finish_3d(ax: Any, points: np.ndarray, pad: float) -> None:
    lo = points.min(axis=0) - pad
    hi = points.max(axis=0) + pad
    # keep every axis at least a quarter of the longest, so no axis collapses
    short = 0.25 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    lo = np.minimum(lo, mid - short / 2)
    hi = np.maximum(hi, mid + short / 2)
    span = hi - lo
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(hi[2], lo[2])  # NED: down is down
    ax.set_box_aspect(tuple(span))
    ax.set_xlabel("x north (m)")
    ax.set_ylabel("y east (m)")
    ax.set_zlabel("z down (m)")


def _time_series(axes: list[Axes], traj: Trajectory, *, label: str | None, color: Any) -> None:
    t = traj.t
    deg = np.degrees
    panels = [
        (traj.position, ("x", "y", "z"), "position (m)", False),
        (deg(traj.state[:, 3:6]), ("roll", "pitch", "yaw"), "attitude (deg)", False),
        (traj.nu[:, 0:3], ("u", "v", "w"), "velocity (m/s)", False),
        (deg(traj.nu[:, 3:6]), ("p", "q", "r"), "rates (deg/s)", False),
        (traj.thrust, traj.thrust_names, "thrust (N)", True),
    ]
    styles = ("-", "--", ":", "-.")
    for ax, (data, names, ylabel, step) in zip(axes, panels, strict=True):
        for j, name in enumerate(names):
            kw: dict[str, Any] = {"ls": styles[j % 4], "lw": 1.3}
            if color is not None:
                kw["color"] = color
                kw["label"] = f"{label} {name}" if label else name
            else:
                kw["label"] = name
            if step:
                ax.step(t, data[:, j], where="post", **kw)
            else:
                ax.plot(t, data[:, j], **kw)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if color is None:
            ax.legend(fontsize=7, ncol=len(names), loc="best")
    axes[-1].set_xlabel("t (s)")


def plot_trajectory(
    traj: Trajectory,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    frames: int = 8,
    vehicle_length: float | None = None,
) -> Figure:
    """The 3-D path with the vehicle's attitude along it, and the time series.

    Parameters
    ----------
    traj : Trajectory
    path : path-like, optional
        Save the figure there as PNG (atomically).
    title : str, optional
    frames : int, optional
        Number of body frames drawn along the path (hull line in grey, body
        x, y, z axes in red, green, blue).  Default 8.
    vehicle_length : float, optional
        Hull length drawn (m); default the trajectory's ``params.length``
        (1.2 m), enlarged on long paths so it stays visible.

    Returns
    -------
    matplotlib.figure.Figure
    """
    length = vehicle_length or float(traj.meta.get("params", {}).get("length", 1.2))
    fig, ax3, axes = _layout()
    _draw_path_3d(ax3, traj, frames=frames, vehicle_length=length)
    scale = _frame_scale(traj.position, length)
    _finish_3d(ax3, traj.position, pad=0.6 * scale)
    _time_series(axes, traj, label=None, color=None)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_comparison(
    trajectories: Mapping[str, Trajectory],
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    frames: int = 4,
) -> Figure:
    """Several trajectories in one figure: 3-D paths and time series, one colour each."""
    fig, ax3, axes = _layout()
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
    allpos = np.vstack([tr.position for tr in trajectories.values()])
    scale = _frame_scale(allpos, 1.2)
    for i, (label, traj) in enumerate(trajectories.items()):
        col = colors[i % len(colors)]
        _draw_path_3d(ax3, traj, color=col, label=label, frames=frames, scale=scale)
        _time_series(axes, traj, label=label, color=col)
    _finish_3d(ax3, allpos, pad=0.6 * scale)
    ax3.legend(loc="upper left", fontsize=8)
    axes[0].legend(fontsize=6, ncol=len(trajectories), loc="best")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_plan(
    traj: Trajectory,
    path: str | os.PathLike[str] | None = None,
    *,
    obstacles: Any = (),
    thrust_bounds: tuple[Any, Any] | None = None,
    target: Any = None,
    title: str | None = None,
    frames: int = 8,
) -> Figure:
    """A plan: 3-D path with attitude, obstacles and target; time series; thrusts with bounds."""
    fig, ax3, axes = _layout()
    _draw_path_3d(ax3, traj, frames=frames, vehicle_length=1.2)
    pts = [traj.position]
    obs = (
        np.asarray(obstacles, dtype=float).reshape(-1, 4)
        if np.size(obstacles)
        else np.zeros((0, 4))
    )
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    for c in obs:
        xs = c[0] + c[3] * np.cos(u) * np.sin(v)
        ys = c[1] + c[3] * np.sin(u) * np.sin(v)
        zs = c[2] + c[3] * np.cos(v)
        ax3.plot_wireframe(xs, ys, zs, color="tab:red", alpha=0.35, linewidth=0.6)
        pts.append(np.array([c[:3] - c[3], c[:3] + c[3]]))
    if target is not None:
        tgt = np.asarray(target, dtype=float)
        ax3.scatter(*tgt[:3], color="k", marker="*", s=80, label="target")
        pts.append(tgt[None, :3])
    allpts = np.vstack(pts)
    scale = _frame_scale(allpts, 1.2)
    _finish_3d(ax3, allpts, pad=0.6 * scale)
    _time_series(axes, traj, label=None, color=None)
    if thrust_bounds is not None:
        lo, hi = (
            np.broadcast_to(np.asarray(b, dtype=float), (traj.thrust.shape[1],))
            for b in thrust_bounds
        )
        for val in (lo.min(), hi.max()):
            if np.isfinite(val):
                axes[-1].axhline(val, color="k", ls="--", lw=0.8)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_estimate(
    result: ClosedLoopResult,
    path: str | os.PathLike[str] | None = None,
    *,
    states: Any = None,
    sigma: float = 2.0,
    title: str | None = None,
) -> Figure:
    """The estimate against the truth, state by state, with its ``sigma``-sigma band.

    Parameters
    ----------
    result : ClosedLoopResult
        From :func:`uv_casadi.closedloop.run_closed_loop`.
    path : path-like, optional
        Save the figure there as PNG (atomically).
    states : sequence of str or int, optional
        The states to draw (names of ``result.state_names``, or indices);
        default all of them (the 12-vector and the current).
    sigma : float, optional
        Half-width of the band in standard deviations (default 2: about 95 %
        of a consistent estimator's errors fall inside).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        One panel per state: truth (black), estimate (blue) and the band
        estimate +- sigma std (shaded); angles in degrees, rates in deg/s.
        The vertical limits follow the run (the first 5 % of the band, the
        broad prior's, may be cut).
    """
    names = list(result.state_names)
    if states is None:
        idx = list(range(len(names)))
    else:
        idx = [names.index(s) if isinstance(s, str) else int(s) for s in states]
    units = {
        "x": "m", "y": "m", "z": "m", "phi": "deg", "theta": "deg", "psi": "deg",
        "u": "m/s", "v": "m/s", "w": "m/s", "p": "deg/s", "q": "deg/s", "r": "deg/s",
    }  # fmt: skip
    cols = 4 if len(idx) > 4 else len(idx)
    rows = -(-len(idx) // cols)
    fig = _new_figure((3.4 * cols, 2.2 * rows + 0.4))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = result.t
    truth, std = result.true_state, result.std()
    err = result.error()
    for k, ax in enumerate(axes.ravel()):
        if k >= len(idx):
            ax.set_visible(False)
            continue
        i = idx[k]
        name = names[i]
        unit = units.get(name, "m/s")
        scale = float(np.degrees(1.0)) if unit.startswith("deg") else 1.0
        # the estimate drawn on the truth's branch of the angle (no jump at +-pi)
        shown = (truth[:, i] + err[:, i]) * scale
        band = sigma * std[:, i] * scale
        ax.fill_between(t, shown - band, shown + band, color="tab:blue", alpha=0.25, lw=0,
                        label=f"{sigma:g} sigma")  # fmt: skip
        ax.plot(t, truth[:, i] * scale, color="k", lw=1.0, label="truth")
        ax.plot(t, shown, color="tab:blue", lw=1.0, label="estimate")
        # limits from the run, not from the broad prior's band of the first samples
        first = len(t) // 20
        lo = min(np.min(truth[:, i] * scale), np.min(shown), np.min((shown - band)[first:]))
        hi = max(np.max(truth[:, i] * scale), np.max(shown), np.max((shown + band)[first:]))
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1e-3) * 0.05
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig
