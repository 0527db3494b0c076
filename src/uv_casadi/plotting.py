"""Figures of trajectories (matplotlib, headless-safe).

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot
state, no display needed); they show inline in Jupyter and save atomically
to PNG.  Angles are plotted in degrees; everything else in SI units.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.ticker import Formatter
from mpl_toolkits.mplot3d import Axes3D

from .files import atomic_path
from .model.kinematics import rotation_matrices

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .closedloop.result import ClosedLoopResult
    from .simulation.results import Trajectory

__all__ = [
    "ANIMATION_SUFFIXES",
    "PathAxes3D",
    "TrajectoryAnimation",
    "animate_trajectory",
    "check_animation_path",
    "continuous_euler",
    "interactive_path",
    "plot_comparison",
    "plot_estimate",
    "plot_path",
    "plot_plan",
    "plot_trajectory",
    "rotation_matrices",
    "save_animation",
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
        if fmt == "png":
            Path(tmp).write_bytes(_png_bytes(fig, dpi))
        else:
            fig.savefig(tmp, format=fmt, dpi=dpi)


def _png_bytes(fig: Figure, dpi: float) -> bytes:
    """The figure as PNG at ``dpi``, drawn once.

    ``savefig`` draws a figure with a layout engine twice: a dry run that lays
    it out (measuring every tick label), then the drawing.  Drawn on an Agg
    canvas directly, the layout runs at the start of the one drawing, with the
    same renderer (its text measurements cached for the drawing): the same
    pixels in some two thirds of the time.  The figure keeps its canvas and
    resolution.
    """
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.image import imsave

    old_canvas, old_dpi = fig.canvas, fig.dpi
    try:
        fig.dpi = dpi
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        buf = io.BytesIO()
        imsave(buf, np.asarray(canvas.buffer_rgba()), format="png", dpi=dpi)
        return buf.getvalue()
    finally:
        fig.dpi = old_dpi
        fig.set_canvas(old_canvas)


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
    box by default, except on figures with constrained layout: see
    :func:`_print_laid_out`).  Nothing happens outside IPython (IPython is never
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
            formatters[mime].for_type(Figure, partial(_print_laid_out, printer, fmt, kwargs))


def _print_laid_out(
    printer: Callable[..., Any], fmt: str, kwargs: Mapping[str, Any], fig: Figure
) -> Any:
    """``printer(fig)``; a figure with constrained layout whole, and a PNG drawn once.

    Constrained layout already keeps every label, title and legend inside the
    figure, and the tight bounding box would measure the whole figure once
    more before drawing it, to crop only the layout's own padding: such a
    figure is shown whole, as :func:`save_figure` writes it, and as PNG (with
    no other ``print_figure_kwargs`` configured) drawn once by
    :func:`_png_bytes`.  Figures without a layout engine (the 3-D path alone,
    an animation's still) keep the configured box.
    """
    import base64

    from matplotlib.layout_engine import ConstrainedLayoutEngine

    if not isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):
        return printer(fig)
    if fmt == "png" and set(kwargs) <= {"bbox_inches"}:
        return base64.b64encode(_png_bytes(fig, fig.dpi)).decode("ascii")
    return printer(fig, bbox_inches=None)


# -- angles ---------------------------------------------------------------------------


def continuous_euler(angles: Any) -> tuple[np.ndarray, np.ndarray]:
    """Euler angles made continuous in time, for time series.

    A trajectory stores roll, pitch and yaw wrapped to (-pi, pi], pitch in
    [-pi/2, pi/2]: a yaw that keeps turning is a saw-tooth, and where the
    pitch passes +-90 deg (a loop) roll and yaw jump by 180 deg while the pitch
    turns back.  ``(phi, theta, psi)`` and ``(phi + pi, pi - theta, psi + pi)``
    are the same attitude, and adding 2 pi to an angle changes nothing, so
    each sample is put on the branch nearest the sample before: the curves
    are continuous, and a loop shows as the pitch going on past 90 deg.

    Parameters
    ----------
    angles : array_like, shape (n, 3)
        Roll, pitch, yaw (rad), zyx convention.

    Returns
    -------
    continuous : numpy.ndarray, shape (n, 3)
        The same attitudes (the same rotation matrices), no two consecutive
        samples more than pi apart in any angle (rad).
    flips : numpy.ndarray of bool, shape (n,)
        True at each sample where the branch changed from the sample before:
        where the pitch passed +-90 deg and the stored roll and yaw flipped.
    """
    a = np.array(angles, dtype=float).reshape(-1, 3)
    n = len(a)
    out = a.copy()
    flips = np.zeros(n, dtype=bool)
    two_pi, pi = 2.0 * math.pi, math.pi
    rows = a.tolist()
    p0, p1, p2 = rows[0] if n else (0.0, 0.0, 0.0)
    branch = 0
    for k in range(1, n):
        r, t, y = rows[k]
        best = None
        for b, (c0, c1, c2) in ((0, (r, t, y)), (1, (r + pi, pi - t, y + pi))):
            c0 += two_pi * round((p0 - c0) / two_pi)
            c1 += two_pi * round((p1 - c1) / two_pi)
            c2 += two_pi * round((p2 - c2) / two_pi)
            dist = max(abs(c0 - p0), abs(c1 - p1), abs(c2 - p2))
            if best is None or dist < best[0]:
                best = (dist, b, c0, c1, c2)
        assert best is not None
        _, b, p0, p1, p2 = best
        out[k] = (p0, p1, p2)
        flips[k] = b != branch
        branch = b
    return out, flips


# -- what is drawn --------------------------------------------------------------------

_STYLES = ("-", "--", ":", "-.")
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _quantities(traj: Trajectory) -> list[tuple[str, str, tuple[str, ...], np.ndarray]]:
    """(quantity, unit, component names, data (n, k)) of the time series, angles in degrees."""
    attitude, _ = continuous_euler(traj.state[:, 3:6])
    return [
        ("position", "m", ("x", "y", "z"), traj.position),
        ("attitude", "deg", ("roll", "pitch", "yaw"), np.degrees(attitude)),
        ("velocity", "m/s", ("u", "v", "w"), traj.nu[:, 0:3]),
        ("rates", "deg/s", ("p", "q", "r"), np.degrees(traj.nu[:, 3:6])),
        ("thrust", "N", traj.thrust_names, traj.thrust),
    ]


def _thrust_bounds(traj: Trajectory, bounds: tuple[Any, Any] | None) -> tuple[float, float]:
    """The lowest lower and highest upper bound (N): given, else the vehicle's, else +-inf."""
    if bounds is None:
        params = traj.meta.get("params", {}) if isinstance(traj.meta, Mapping) else {}
        bounds = (params.get("thrust_min"), params.get("thrust_max"))
    lo, hi = (-np.inf if b is None else b for b in bounds)
    return float(np.min(lo)), float(np.max(hi))


def _scale_thrust_axis(ax: Axes, data: np.ndarray, bounds: tuple[float, float]) -> None:
    """Vertical limits from the thrusts; the bounds drawn, and in view only when near them.

    A bound within half the thrusts' range of them is in view (a plan that
    saturates shows it); one farther off is named in the legend as off scale,
    so that thrusts of 3 N under bounds of 40 N do not look flat.
    """
    lo, hi = float(np.min(data)), float(np.max(data))
    span = hi - lo
    pad = 0.08 * span if span > 0 else max(0.05 * max(abs(lo), abs(hi)), 0.5)
    reach = 0.5 * max(span, 2 * pad)
    view_lo, view_hi = lo - pad, hi + pad
    shown, off = [], []
    for b in bounds:
        if not np.isfinite(b):
            continue
        if lo - reach <= b <= hi + reach:
            shown.append(b)
            view_lo, view_hi = min(view_lo, b - pad), max(view_hi, b + pad)
        else:
            off.append(b)
    for i, b in enumerate(shown):
        ax.axhline(b, color="k", ls="--", lw=0.9, label="bound" if i == 0 else None)
    if off:
        label = f"bound{'s' if len(off) > 1 else ''} {' / '.join(f'{b:g}' for b in off)} N"
        ax.plot([], [], color="k", ls="--", lw=0.9, label=f"{label} (off scale)")
    ax.set_ylim(view_lo, view_hi)


def _outside_legend(ax: Axes, **kwargs: Any) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
              borderaxespad=0.0, handlelength=2.2, **kwargs)  # fmt: skip


def _mark_flips(ax: Axes, t: np.ndarray, flips: np.ndarray, *, label: bool) -> None:
    for i, tk in enumerate(t[flips]):
        ax.axvline(tk, color="0.45", ls=":", lw=1.0,
                   label="pitch past \u00b190\u00b0" if label and i == 0 else None)  # fmt: skip


# -- layouts --------------------------------------------------------------------------


def _single_layout() -> tuple[Figure, Any, list[Axes]]:
    """The 3-D path on the left, five time series sharing t on the right (a gap between)."""
    fig = _new_figure((14.0, 8.5))
    grid = fig.add_gridspec(5, 3, width_ratios=(1.25, 0.18, 1.0))
    ax3 = fig.add_subplot(grid[:, 0], axes_class=PathAxes3D)
    axes = [fig.add_subplot(grid[i, 2]) for i in range(5)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    return fig, ax3, axes


def _draw_series(axes: list[Axes], traj: Trajectory, bounds: tuple[float, float]) -> None:
    t = traj.t
    _, flips = continuous_euler(traj.state[:, 3:6])
    for ax, (quantity, unit, names, data) in zip(axes, _quantities(traj), strict=True):
        step = quantity == "thrust"
        for j, name in enumerate(names):
            kw: dict[str, Any] = {"ls": _STYLES[j % 4], "lw": 1.3, "label": name}
            if step:
                ax.step(t, data[:, j], where="post", **kw)
            else:
                ax.plot(t, data[:, j], **kw)
        if quantity == "attitude":
            _mark_flips(ax, t, flips, label=True)
        if step:
            _scale_thrust_axis(ax, data, bounds)
        ax.set_ylabel(f"{quantity} ({unit})")
        ax.grid(True, alpha=0.3)
        _outside_legend(ax, title="continuous" if quantity == "attitude" else None,
                        title_fontsize=7)  # fmt: skip
    axes[-1].set_xlabel("t (s)")


# -- 3-D axes whose tick labels give way --------------------------------------------


class _BlankableFormatter(Formatter):
    """A tick formatter that writes nothing at the values in :attr:`blank`."""

    def __init__(self, base: Formatter) -> None:
        self.base = base
        self.blank: set[float] = set()

    def set_axis(self, axis: Any) -> None:
        super().set_axis(axis)
        self.base.set_axis(axis)

    def set_locs(self, locs: Any) -> None:
        super().set_locs(locs)
        self.base.set_locs(locs)

    def get_offset(self) -> str:
        return self.base.get_offset()

    def __call__(self, x: float, pos: int | None = None) -> str:
        return "" if round(float(x), 9) in self.blank else self.base(x, pos)


class PathAxes3D(Axes3D):
    """3-D axes of a path: before each draw, the tick labels that would overlap a label go.

    Where a side of the box is short on the screen, matplotlib's tick labels
    run into the axis labels or into the tick labels of the next side.  A
    draw whose view, limits, box or resolution differ from the last one's
    first lays the axes out on a scratch renderer of the same size (nothing
    rasterised), measures the labels, and blanks each tick label that
    overlaps an axis label or a tick label kept before it (the axis labels
    always stay).  A layout engine's dry run and the drawing after it share
    one measurement.
    """

    _blanked_for: Any = None

    def draw(self, renderer: Any) -> None:
        # the box as Axes3D.draw sets it first (its aspect), so that the key of a layout's
        # dry run and of the drawing after it agree and the labels are measured once
        locator = self.get_axes_locator()
        self.apply_aspect(locator(self, renderer) if locator else None)
        # the same view, limits, size and resolution as the last draw: the same labels collide
        key = (self.get_w_lims(), self.elev, self.azim, self.roll, tuple(self.bbox.bounds),
               self.get_figure(root=True).dpi)  # fmt: skip
        if key != self._blanked_for:
            self._blank_colliding_ticks()
            self._blanked_for = key
        super().draw(renderer)

    def _blank_colliding_ticks(self) -> None:
        from matplotlib.backends.backend_agg import RendererAgg

        axes = (self.xaxis, self.yaxis, self.zaxis)
        formatters = []
        for axis in axes:
            fmt = axis.get_major_formatter()
            if not isinstance(fmt, _BlankableFormatter):
                fmt = _BlankableFormatter(fmt)
                axis.set_major_formatter(fmt)
            fmt.blank.clear()
            formatters.append(fmt)
        fig = self.get_figure(root=True)
        assert fig is not None
        scratch = RendererAgg(int(fig.bbox.width) + 1, int(fig.bbox.height) + 1, fig.dpi)
        # the labels placed and measured, nothing rasterised (RendererBase._draw_disabled: what
        # matplotlib's own layout runs use)
        with scratch._draw_disabled():  # type: ignore[attr-defined]
            super().draw(scratch)
        kept = [a.label.get_window_extent(scratch) for a in axes if a.label.get_text()]
        for axis, fmt in zip(axes, formatters, strict=True):
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks():
                label = tick.label1
                if not (label.get_visible() and label.get_text()) or not lo <= tick.get_loc() <= hi:
                    continue
                box = label.get_window_extent(scratch)
                if any(box.overlaps(other) for other in kept):
                    fmt.blank.add(round(float(tick.get_loc()), 9))
                else:
                    kept.append(box)


# -- the 3-D path ---------------------------------------------------------------------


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
    """The hull's drawn length (m): its own, or 8 % of the path's extent when that is more."""
    extent = float(np.max(np.ptp(pos, axis=0))) if len(pos) > 1 else 0.0
    return max(vehicle_length, 0.08 * extent)


def _box(points: np.ndarray, pad: float) -> tuple[np.ndarray, np.ndarray]:
    """The box around ``points`` (NED, m): padded, each side at least a third of the longest."""
    lo = points.min(axis=0) - pad
    hi = points.max(axis=0) + pad
    short = MIN_SIDE * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    return np.minimum(lo, mid - short / 2), np.maximum(hi, mid + short / 2)


def _finish_3d(ax: Any, points: np.ndarray, pad: float) -> None:
    """Limits fitted to ``points``, equal scale on the three axes, z down, readable ticks."""
    from matplotlib.ticker import MaxNLocator

    lo, hi = _box(points, pad)
    span = hi - lo
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(hi[2], lo[2])  # NED: down is down
    ax.set_box_aspect(tuple(span))
    longest = float(np.max(span))
    for axis, s in zip((ax.xaxis, ax.yaxis, ax.zaxis), span, strict=True):
        # as many ticks as the side has room for: a short side gets two or three
        axis.set_major_locator(
            MaxNLocator(nbins=max(1, round(5 * s / longest)), steps=[1, 2, 2.5, 5, 10])
        )
    ax.set_xlabel("x north (m)", labelpad=LABELPAD)
    ax.set_ylabel("y east (m)", labelpad=LABELPAD)
    ax.set_zlabel("z down (m)", labelpad=LABELPAD)


# -- figures --------------------------------------------------------------------------


def plot_trajectory(
    traj: Trajectory,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    frames: int = 8,
    vehicle_length: float | None = None,
    thrust_bounds: tuple[Any, Any] | None = None,
) -> Figure:
    """The 3-D path with the vehicle's attitude along it, and the time series.

    Parameters
    ----------
    traj : Trajectory
    path : path-like, optional
        Save the figure there (atomically; :func:`save_figure`).
    title : str, optional
    frames : int, optional
        Number of body frames drawn along the path (hull line in grey, body
        x, y, z axes in red, green, blue).  Default 8.
    vehicle_length : float, optional
        Hull length drawn (m); default the trajectory's ``params.length``
        (1.2 m), enlarged on long paths so it stays visible.
    thrust_bounds : (lower, upper), optional
        Thrust bounds (N, numbers or one per thruster) drawn on the thrust
        panel; default the vehicle's ``thrust_min``/``thrust_max`` from
        ``traj.meta["params"]``, if any.

    Returns
    -------
    matplotlib.figure.Figure
        On the left the path (NED, z down, equal scale on the axes, the box
        fitted to the path); on the right position (m), attitude (deg,
        continuous: see :func:`continuous_euler`; dotted lines where the
        pitch passes +-90 deg), body velocity (m/s), rates (deg/s) and thrust
        (N, limits from the thrusts: a bound far from them is named in the
        legend as off scale).
    """
    length = vehicle_length or float(traj.meta.get("params", {}).get("length", 1.2))
    fig, ax3, axes = _single_layout()
    _draw_path_3d(ax3, traj, frames=frames, vehicle_length=length)
    scale = _frame_scale(traj.position, length)
    _finish_3d(ax3, traj.position, pad=0.6 * scale)
    _draw_series(axes, traj, _thrust_bounds(traj, thrust_bounds))
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_path(
    traj: Trajectory,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    frames: int = 8,
    vehicle_length: float | None = None,
) -> Figure:
    """The 3-D path alone, with body frames along it (the left panel of :func:`plot_trajectory`).

    Parameters and return as :func:`plot_trajectory`.
    """
    from matplotlib.figure import Figure

    length = vehicle_length or float(traj.meta.get("params", {}).get("length", 1.2))
    _show_figures_in_ipython()
    fig = Figure(figsize=(7.5, 6.5))  # margins for the 3-D labels (no layout engine sees them)
    fig.subplots_adjust(**ANIMATION_MARGINS)
    ax3 = fig.add_subplot(axes_class=PathAxes3D)
    _draw_path_3d(ax3, traj, frames=frames, vehicle_length=length)
    _finish_3d(ax3, traj.position, pad=0.6 * _frame_scale(traj.position, length))
    if title:
        ax3.set_title(title)
    if path is not None:
        save_figure(fig, path)
    return fig


LABELPAD = 10
MIN_SIDE = 1 / 3

COMPARE_SCALE_RATIO = 5.0
"""Paths whose extents differ by more than this get a 3-D panel each in :func:`plot_comparison`."""


def _groups_of_a_size(trajectories: Mapping[str, Trajectory]) -> list[list[str]]:
    """The labels grouped by the size of their paths: within a group, extents within
    :data:`COMPARE_SCALE_RATIO` of the group's smallest (in the order of the labels)."""
    extents = {k: max(float(np.max(np.ptp(tr.position, axis=0))), 1e-9)
               for k, tr in trajectories.items()}  # fmt: skip
    groups: list[list[str]] = []
    for k in sorted(extents, key=extents.__getitem__):
        if groups and extents[k] <= COMPARE_SCALE_RATIO * extents[groups[-1][0]]:
            groups[-1].append(k)
        else:
            groups.append([k])
    order = list(trajectories)
    for g in groups:
        g.sort(key=order.index)
    return sorted(groups, key=lambda g: order.index(g[0]))


def plot_comparison(
    trajectories: Mapping[str, Trajectory],
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    frames: int = 4,
) -> Figure:
    """Several trajectories in one figure, one colour each, one quantity per panel.

    Parameters
    ----------
    trajectories : mapping of str to Trajectory
        Label -> trajectory (at most six are told apart by colour).
    path : path-like, optional
        Save the figure there (atomically; :func:`save_figure`).
    title : str, optional
    frames : int, optional
        Body frames drawn along each path.

    Returns
    -------
    matplotlib.figure.Figure
        On the left the 3-D paths: in one box when their extents are within
        :data:`COMPARE_SCALE_RATIO` of each other, else one box each, fitted
        to its path (a 2 m path is not squashed in a 175 m box).  On the
        right one panel per quantity (x, y, z; roll, pitch, yaw, continuous;
        u, v, w; p, q, r; each thrust), and a legend of the labels above
        them.
    """
    from matplotlib.lines import Line2D

    if not trajectories:
        from .errors import InputError

        raise InputError("trajectories", "must hold at least one trajectory, got none")
    labels = list(trajectories)
    colours = {label: _COLOURS[i % len(_COLOURS)] for i, label in enumerate(labels)}
    n_thr = max(tr.thrust.shape[1] for tr in trajectories.values())
    fig = _new_figure((16.0, 10.0))
    # a margin on the left and a gap in the middle for the 3-D labels
    outer = fig.add_gridspec(1, 4, width_ratios=(0.05, 1.1, 0.16, 1.9))
    groups = _groups_of_a_size(trajectories)
    shared = len(groups) == 1
    # (and a strip below them for the lowest box's labels)
    left = outer[0, 1].subgridspec(len(groups) + 1, 1, hspace=0.12,
                                   height_ratios=[1.0] * len(groups) + [0.06])  # fmt: skip
    for g, group in enumerate(groups):
        ax3 = fig.add_subplot(left[g, 0], axes_class=PathAxes3D)
        pos = np.vstack([trajectories[k].position for k in group])
        scale = _frame_scale(pos, 1.2)
        for k in group:
            _draw_path_3d(ax3, trajectories[k], color=colours[k], label=k, frames=frames,
                          scale=scale)  # fmt: skip
        _finish_3d(ax3, pos, pad=0.6 * scale)
        if not shared:
            ax3.set_title(", ".join(group), fontsize=10)
    # one panel per quantity
    right = outer[0, 3].subgridspec(5, 1, hspace=0.0)
    axes: list[Axes] = []
    for row in range(5):
        count = n_thr if row == 4 else 3
        cells = right[row, 0].subgridspec(1, count)
        for col in range(count):
            ax = fig.add_subplot(cells[0, col], sharex=axes[0] if axes else None)
            axes.append(ax)
    for label, traj in trajectories.items():
        t = traj.t
        quantities = _quantities(traj)
        panel = 0
        for row, (quantity, _, _names, data) in enumerate(quantities):
            count = n_thr if row == 4 else 3
            for col in range(count):
                ax = axes[panel]
                panel += 1
                if col >= data.shape[1]:
                    continue
                if quantity == "thrust":
                    ax.step(t, data[:, col], where="post", color=colours[label], lw=1.3)
                else:
                    ax.plot(t, data[:, col], color=colours[label], lw=1.3)
                if quantity == "attitude":
                    _mark_flips(ax, t, continuous_euler(traj.state[:, 3:6])[1], label=False)
    panel = 0
    for row, (_quantity, unit, names, _) in enumerate(
        _quantities(next(iter(trajectories.values())))
    ):
        count = n_thr if row == 4 else 3
        for col in range(count):
            ax = axes[panel]
            panel += 1
            name = names[col] if col < len(names) else f"f{col + 1}"
            ax.set_title(f"{name} ({unit})", fontsize=9, pad=3)
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=8)
            if row < 4:
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel("t (s)", fontsize=9)
    handles = [Line2D([], [], color=colours[k], lw=2.0) for k in labels]
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), frameon=False)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def _draw_obstacles(ax: Any, obstacles: Any, target: Any) -> list[np.ndarray]:
    """Spheres (k, 4) as red wire frames and the target's position as a star; their extremes."""
    pts = []
    obs = np.asarray(obstacles, dtype=float).reshape(-1, 4) if np.size(obstacles) else ()
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    for c in obs:
        xs = c[0] + c[3] * np.cos(u) * np.sin(v)
        ys = c[1] + c[3] * np.sin(u) * np.sin(v)
        zs = c[2] + c[3] * np.cos(v)
        ax.plot_wireframe(xs, ys, zs, color="tab:red", alpha=0.35, linewidth=0.6)
        pts.append(np.array([c[:3] - c[3], c[:3] + c[3]]))
    if target is not None:
        tgt = np.asarray(target, dtype=float)
        ax.scatter(*tgt[:3], color="k", marker="*", s=80, label="target")
        pts.append(tgt[None, :3])
    return pts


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
    """A plan: 3-D path with attitude, obstacles and target; time series; thrusts with bounds.

    Parameters
    ----------
    traj : Trajectory
        The plan (:attr:`uv_casadi.ocp.PlanResult.trajectory`).
    path : path-like, optional
        Save the figure there (atomically; :func:`save_figure`).
    obstacles : array_like, shape (k, 4), optional
        Spheres ``x, y, z, r`` (m), drawn as red wire frames.
    thrust_bounds : (lower, upper), optional
        The plan's thrust bounds (N); default the vehicle's, from the
        trajectory's ``meta["params"]``.  The thrust axis is scaled to the
        thrusts, the bounds marked (see :func:`plot_trajectory`).
    target : array_like, optional
        The target pose (its position is drawn as a black star).
    title : str, optional
    frames : int, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax3, axes = _single_layout()
    _draw_path_3d(ax3, traj, frames=frames, vehicle_length=1.2)
    allpts = np.vstack([traj.position, *_draw_obstacles(ax3, obstacles, target)])
    scale = _frame_scale(allpts, 1.2)
    _finish_3d(ax3, allpts, pad=0.6 * scale)
    _draw_series(axes, traj, _thrust_bounds(traj, thrust_bounds))
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


# -- animation ------------------------------------------------------------------------

ANIMATION_MARGINS = {"left": 0.1, "right": 0.86, "bottom": 0.14, "top": 0.9}
"""Where the 3-D box of an animation sits in its figure: room for the axis labels."""

ANIMATION_SUFFIXES = (".gif", ".mp4")
"""The formats of an animation file, chosen by its suffix (any case)."""


class TrajectoryAnimation(FuncAnimation):
    """The vehicle moving along its path: a :class:`matplotlib.animation.FuncAnimation`.

    Made by :func:`animate_trajectory`.  In Jupyter the cell's value shows
    inline as an animated GIF (``_repr_html_``); :meth:`to_jshtml` (of
    FuncAnimation) gives a player with a time slider instead, slower to make.
    :func:`save_animation` writes a file.

    Attributes
    ----------
    frame_times : numpy.ndarray, shape (n_frames,)
        The trajectory's time (s) of each frame.
    frame_index : numpy.ndarray of int, shape (n_frames,)
        The row at or before each frame's time: its thrust is drawn (zero-order
        hold).  The pose is the row's on a row, else interpolated between the
        rows around (position linearly, attitude by slerp).
    fps : int
        Frames per second of the playback.
    figure : matplotlib.figure.Figure
    moving : list of Artist
        What each frame redraws (path travelled, hull, body axes, thrust
        arrows, clock); the rest of the figure is still.
    draw_function : callable
        ``draw_function(k)`` puts the moving artists where frame ``k`` has them.
    hull : list of numpy.ndarray, shape (3, m)
        The hull's outlines in NED (m): two meridians (tail to nose and
        back) and the mid ring, as the last frame drew them.
    """

    frame_index: np.ndarray
    frame_times: np.ndarray
    fps: int
    figure: Figure
    moving: list[Any]
    draw_function: Callable[[int], list[Any]]
    hull: list[np.ndarray]

    def draw_frame(self, k: int) -> None:
        """Put the moving parts where frame ``k`` (0-based) has them, as playing or saving does."""
        self.draw_function(k)

    def hull_axis(self) -> tuple[np.ndarray, np.ndarray]:
        """The drawn hull's centre (m, NED, shape (3,)) and unit nose direction, as drawn now."""
        outline = self.hull[0]
        tail, nose = outline[:, 0], outline[:, outline.shape[1] // 2 - 1]
        return 0.5 * (tail + nose), (nose - tail) / np.linalg.norm(nose - tail)

    def frames_rgba(self) -> Iterator[np.ndarray]:
        """Each frame as an RGBA image, shape (height, width, 4), uint8.

        The still parts are drawn once; each frame restores them and draws
        only :attr:`moving` over them (Agg's blitting), so a frame costs a
        few lines, not a 3-D figure.
        """
        from matplotlib.backend_bases import FigureCanvasBase
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        fig = self.figure
        canvas = FigureCanvasAgg(fig)
        try:
            for artist in self.moving:
                artist.set_visible(False)
            canvas.draw()
            still = canvas.copy_from_bbox(fig.bbox)
            for artist in self.moving:
                artist.set_visible(True)
            for k in range(len(self.frame_index)):
                self.draw_function(k)
                canvas.restore_region(still)
                for artist in self.moving:
                    fig.draw_artist(artist)
                yield np.asarray(canvas.buffer_rgba()).copy()
        finally:
            for artist in self.moving:
                artist.set_visible(True)
            FigureCanvasBase(fig)  # no Agg canvas left behind (its draw_idle would draw)

    def write_mp4(self, path: str | os.PathLike[str]) -> None:
        """Encode every frame of :meth:`frames_rgba` to an MP4 file at ``path`` (H.264, or
        ffmpeg's default MP4 codec), piping raw frames to ffmpeg.

        Needs ffmpeg (:func:`ffmpeg_available`); ``path`` is written by ffmpeg
        directly (:func:`save_animation` makes it atomic).
        """
        import subprocess

        import matplotlib

        frames = self.frames_rgba()
        first = next(frames)
        height, width = first.shape[:2]
        command = [
            str(matplotlib.rcParams["animation.ffmpeg_path"]), "-y", "-loglevel", "error",
            "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}",
            "-r", str(self.fps), "-i", "-", "-an",
            "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", str(path),
        ]  # fmt: skip
        proc = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        assert proc.stdin is not None
        try:
            proc.stdin.write(first.tobytes())
            for frame in frames:
                proc.stdin.write(frame.tobytes())
        except BrokenPipeError:
            pass  # ffmpeg stopped: its message follows
        finally:
            proc.stdin.close()
            err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
            code = proc.wait()
        if code:
            raise RuntimeError(f"ffmpeg could not write {path}: {err.strip()[-400:]}")

    def to_gif(self) -> bytes:
        """The animation as GIF bytes: every frame, looping.

        GIF counts a frame's duration in hundredths of a second: ``1000 / fps``
        ms is rounded to them (10 fps plays at 10 fps, 15 fps at 14.3).
        """
        import io
        import itertools

        from matplotlib.colors import to_rgb
        from PIL import Image

        frames = self.frames_rgba()
        # one palette for all frames, no dithering (a palette per frame would cost most of the
        # time): the first frame's colours and those of every moving part, in a strip below it
        first = next(frames)[..., :3]
        colours = [a.get_color() for a in self.moving if hasattr(a, "get_color")]
        strip = np.repeat(np.array([[to_rgb(c) for c in colours]]) * 255, 40, axis=0)
        strip = np.resize(strip.astype(np.uint8), (40, first.shape[1], 3))
        palette = Image.fromarray(np.vstack([first, strip])).quantize(
            colors=96, dither=Image.Dither.NONE
        )
        images = [
            Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE)
            for rgb in itertools.chain([first], (f[..., :3] for f in frames))
        ]
        buf = io.BytesIO()
        images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / self.fps), loop=0, optimize=False)  # fmt: skip
        return buf.getvalue()

    def _repr_html_(self) -> str:
        import base64

        data = base64.b64encode(self.to_gif()).decode("ascii")
        return f'<img src="data:image/gif;base64,{data}" alt="the vehicle moving along its path"/>'


def _thruster_geometry(traj: Trajectory, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Thruster positions (m, body) and unit directions, from the trajectory's vehicle."""
    n = traj.thrust.shape[1]
    resolved = traj.meta.get("params", {}).get("resolved", {}) if traj.meta else {}
    pos = np.asarray(resolved.get("thruster_positions", ()), dtype=float).reshape(-1, 3)
    dirs = np.asarray(resolved.get("thruster_directions", ()), dtype=float).reshape(-1, 3)
    if len(pos) != n or len(dirs) != n:  # no record of the vehicle: at the stern, pushing +x
        angle = 2 * np.pi * (np.arange(n) + 0.5) / max(n, 1)
        pos = np.column_stack([np.full(n, -0.5 * length), 0.1 * np.cos(angle),
                               0.1 * np.sin(angle)])  # fmt: skip
        dirs = np.tile([1.0, 0.0, 0.0], (n, 1))
    return pos, dirs


def animate_trajectory(
    traj: Trajectory,
    path: str | os.PathLike[str] | None = None,
    *,
    fps: int = 15,
    speed: float = 1.0,
    title: str | None = None,
    vehicle_length: float | None = None,
    figsize: tuple[float, float] = (7.0, 6.0),
    dpi: int = 80,
    obstacles: Any = (),
    target: Any = None,
) -> TrajectoryAnimation:
    """The vehicle moving along its path: hull, body frame, thrust arrows and a clock.

    Parameters
    ----------
    traj : Trajectory
    path : path-like, optional
        Save the animation there (:func:`save_animation`: ``.gif``, or
        ``.mp4`` when ffmpeg is installed), atomically.
    fps : int, optional
        Frames per second, 1 to 60 (default 15): the trajectory is shown
        every ``speed / fps`` seconds of its time, and at its end; a 5 s run
        at 15 fps is 76 frames whatever its step (between the rows of a
        coarse grid, a plan's, the pose is interpolated).
    speed : float, optional
        Seconds of the trajectory per second of playback (default 1: real time).
    title : str, optional
    vehicle_length : float, optional
        Hull length drawn (m); default the vehicle's (``meta["params"]``,
        1.2 m), enlarged to 8 % of the path's extent on long paths (the
        radius in proportion).
    figsize : (float, float), optional
        Inches.
    dpi : int, optional
        Resolution of the frames (pixels per inch).
    obstacles : array_like, shape (k, 4), optional
        Spheres ``x, y, z, r`` (m) drawn still, as red wire frames (a plan's).
    target : array_like, optional
        A target pose, its position drawn as a black star.

    Returns
    -------
    TrajectoryAnimation
        A :class:`matplotlib.animation.FuncAnimation`; in Jupyter the cell's
        value plays inline.  Each frame shows the path to come (dotted) and
        travelled (solid purple), the hull (grey: two meridians and the mid
        ring of a spheroid), its body axes (x red, y green, z blue), one
        orange arrow per thruster pushing the hull there (its head, the dot,
        on the thruster; along the thrust direction, of length proportional
        to the thrust: the largest ``|f|`` of the run is half a hull, a
        reverse thrust points back), and the clock.  The box is that
        of :func:`plot_trajectory` (NED, z down, equal scale).

    Raises
    ------
    InputError
        ``fps`` not an integer from 1 to 60, ``speed`` not a positive
        number, ``traj`` of fewer than two rows, or ``path`` as for
        :func:`check_animation_path`.
    """
    from matplotlib.figure import Figure

    from .errors import InputError
    from .validation import check_integer, check_number

    fps = check_integer("fps", fps, minimum=1, maximum=60)
    speed = check_number("speed", speed, positive=True)
    if len(traj) < 2:
        raise InputError("traj", f"must have at least two rows to animate, got {len(traj)}")
    if path is not None:
        check_animation_path(path)
    params = traj.meta.get("params", {}) if traj.meta else {}
    true_length = float(params.get("length", 1.2))
    radius = float(params.get("hull_radius", 0.1))
    pos = traj.position
    scale = _frame_scale(pos, vehicle_length or true_length)  # the drawn hull length (m)
    grow = scale / true_length
    from scipy.spatial.transform import Rotation, Slerp

    t = traj.t
    eps = 1e-9 * (t[-1] - t[0])
    times = np.arange(t[0], t[-1] + eps, speed / fps)
    if times[-1] < t[-1] - eps:  # the last frame shows the end
        times = np.append(times, t[-1])
    index = np.searchsorted(t, times + eps, side="right") - 1
    # between rows (a plan's grid is coarser than the frames): position linear, attitude by
    # slerp; on a row, the row's own
    centres = np.column_stack([np.interp(times, t, traj.position[:, j]) for j in range(3)])
    turn = Slerp(t, Rotation.from_matrix(rotation_matrices(traj.state[:, 3:6])))
    rots = turn(np.clip(times, t[0], t[-1])).as_matrix()
    on_row = np.abs(times - t[index]) <= eps
    centres[on_row] = traj.position[index[on_row]]
    rots[on_row] = rotation_matrices(traj.state[index[on_row], 3:6])
    thr_pos, thr_dir = _thruster_geometry(traj, true_length)
    f_max = float(np.max(np.abs(traj.thrust))) or 1.0

    # the hull in the body frame, at the drawn size: a spheroid's two meridians and mid ring
    s = np.linspace(-np.pi / 2, np.pi / 2, 25)
    half, r = 0.5 * scale, radius * grow
    meridian = np.concatenate([np.sin(s), np.sin(s[::-1])]) * half
    profile = np.concatenate([np.cos(s), -np.cos(s[::-1])]) * r
    zeros = np.zeros_like(meridian)
    ring = np.linspace(0, 2 * np.pi, 33)
    outlines = [
        np.vstack([meridian, profile, zeros]),
        np.vstack([meridian, zeros, profile]),
        np.vstack([np.zeros_like(ring), r * np.cos(ring), r * np.sin(ring)]),
    ]

    _show_figures_in_ipython()
    fig = Figure(figsize=figsize, dpi=dpi)  # a fixed layout: the same in every frame
    fig.subplots_adjust(**ANIMATION_MARGINS)
    ax: Any = fig.add_subplot(axes_class=PathAxes3D)
    ax.plot(*pos.T, color="0.6", ls=":", lw=1.0)
    shown = [pos, *_draw_obstacles(ax, obstacles, target)]
    (done,) = ax.plot([], [], [], color="tab:purple", lw=1.6)
    hull = [ax.plot([], [], [], color="0.2", lw=1.6)[0] for _ in outlines]
    body = [ax.plot([], [], [], color=c, lw=1.6)[0] for c in ("tab:red", "tab:green", "tab:blue")]
    arrows = [ax.plot([], [], [], color="tab:orange", lw=2.2, marker="o", ms=3.5, markevery=[1])[0]
              for _ in thr_pos]  # fmt: skip
    clock = ax.text2D(0.02, 0.97, "", transform=ax.transAxes, fontsize=11, family="monospace")
    _finish_3d(ax, np.vstack(shown), pad=0.6 * scale)
    ax.set_title(title or "", fontsize=10)
    drawn = [np.zeros((3, 0)) for _ in outlines]

    def draw(k: int) -> list[Any]:
        i, rot, c = int(index[k]), rots[k], centres[k]
        done.set_data_3d(*np.column_stack([pos[: i + 1].T, c[:, None]]))
        for j, (line, outline) in enumerate(zip(hull, outlines, strict=True)):
            drawn[j] = c[:, None] + rot @ outline
            line.set_data_3d(*drawn[j])
        for axis, line in enumerate(body):
            line.set_data_3d(*np.column_stack([c, c + 0.6 * scale * rot[:, axis]]))
        for j, line in enumerate(arrows):
            head = c + rot @ (thr_pos[j] * grow)  # the thruster, pushed along its direction
            tail = head - rot @ thr_dir[j] * (0.5 * scale * traj.thrust[i, j] / f_max)
            line.set_data_3d(*np.column_stack([tail, head]))
        clock.set_text(f"t = {times[k]:6.2f} s")
        return [done, *hull, *body, *arrows, clock]

    draw(0)
    anim = TrajectoryAnimation(fig, draw, frames=len(index), interval=1000.0 / fps, blit=False,
                               repeat=True)  # fmt: skip
    anim.frame_index = index
    anim.frame_times = times
    anim.fps = fps
    anim.figure = fig
    anim.moving = [done, *hull, *body, *arrows, clock]
    anim.draw_function = draw
    anim.hull = drawn
    # it is drawn by frames_rgba, not by matplotlib's save or show: no warning when it goes
    setattr(anim, "_draw_was_started", True)  # noqa: B010
    if path is not None:
        save_animation(anim, path)
    return anim


def ffmpeg_available() -> bool:
    """Whether matplotlib can write an MP4: ffmpeg on the PATH, or the binary of imageio-ffmpeg.

    Where no ``ffmpeg`` is on the PATH and the optional ``imageio-ffmpeg``
    package is installed (the ``test`` and ``notebooks`` extras install it),
    matplotlib's ``animation.ffmpeg_path`` is pointed at the binary it ships.
    """
    import matplotlib
    from matplotlib.animation import writers

    if writers.is_available("ffmpeg"):
        return True
    try:
        import imageio_ffmpeg
    except ImportError:
        return False
    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:  # the package without a binary for this platform
        return False
    matplotlib.rcParams["animation.ffmpeg_path"] = exe
    return bool(writers.is_available("ffmpeg"))


def check_animation_path(path: str | os.PathLike[str]) -> str:
    """The writer an animation file needs, by its suffix: ``"pillow"`` or ``"ffmpeg"``.

    Raises
    ------
    InputError
        ``path``: a suffix other than ``.gif`` or ``.mp4`` (any case), or
        ``.mp4`` without ffmpeg (:func:`ffmpeg_available`).
    """
    from pathlib import Path

    from .errors import InputError

    suffix = Path(path).suffix
    if suffix.lower() not in ANIMATION_SUFFIXES:
        raise InputError(
            "path",
            f"{path}: the suffix names the animation's format: .gif or .mp4, got "
            + (repr(suffix) if suffix else "none"),
        )
    if suffix.lower() == ".gif":
        return "pillow"
    if not ffmpeg_available():
        raise InputError(
            "path",
            f"{path}: an .mp4 needs ffmpeg, which is not installed (pip install imageio-ffmpeg, "
            "or ffmpeg on the PATH); write a .gif instead",
        )
    return "ffmpeg"


def save_animation(anim: TrajectoryAnimation, path: str | os.PathLike[str]) -> None:
    """Save an animation atomically (whole or not at all): GIF, or MP4 through ffmpeg.

    Both are written from :meth:`TrajectoryAnimation.frames_rgba`: a GIF by
    Pillow, an MP4 by ffmpeg (:meth:`TrajectoryAnimation.write_mp4`).

    Raises
    ------
    InputError
        ``path``: as :func:`check_animation_path` (nothing is written).
    """
    from pathlib import Path

    kind = check_animation_path(path)
    with atomic_path(path, suffix=Path(path).suffix) as tmp:
        if kind == "pillow":
            tmp.write_bytes(anim.to_gif())
        else:
            anim.write_mp4(tmp)


# -- the interactive view (plotly) ------------------------------------------------------

PLOTLY_HINT = "pip install 'uv_casadi[notebooks]' (or pip install plotly)"
"""How to get plotly, for the interactive view's error."""


def interactive_path(
    trajectories: Trajectory | Mapping[str, Trajectory],
    *,
    frames: int = 60,
    title: str | None = None,
    vehicle_length: float | None = None,
) -> Any:
    """The 3-D path to rotate, zoom and scrub through time, in a notebook (plotly).

    Parameters
    ----------
    trajectories : Trajectory or mapping of str to Trajectory
        One run, or several by label (each path in its colour; the slider
        moves every vehicle to the same time).
    frames : int, optional
        Times on the slider, evenly spaced over the longest run (default 60).
    title : str, optional
    vehicle_length : float, optional
        Hull length drawn (m); default as :func:`plot_trajectory`.

    Returns
    -------
    plotly.graph_objects.Figure
        NED axes (z down, equal scale: ``aspectmode="data"``); per run its
        path, and at the slider's time its hull (grey line, tail to nose)
        and body axes (x red, y green, z blue).  Shown by the notebook as
        the cell's value; ``fig.write_html("view.html")`` keeps it.

    Raises
    ------
    ImportError
        Without plotly, naming the extra to install (:data:`PLOTLY_HINT`).
    InputError
        ``frames`` not an integer from 2 to 1000, or no trajectory.
    """
    try:
        import plotly.graph_objects as go
    except ImportError:
        raise ImportError(f"the interactive view needs plotly: {PLOTLY_HINT}") from None
    from .errors import InputError
    from .validation import check_integer

    frames = check_integer("frames", frames, minimum=2, maximum=1000)
    runs = {"trajectory": trajectories} if not isinstance(trajectories, Mapping) else trajectories
    if not runs:
        raise InputError("trajectories", "must hold at least one trajectory, got none")
    allpos = np.vstack([tr.position for tr in runs.values()])
    length = vehicle_length or float(
        next(iter(runs.values())).meta.get("params", {}).get("length", 1.2)
    )
    scale = _frame_scale(allpos, length)
    t0 = min(float(tr.t[0]) for tr in runs.values())
    t1 = max(float(tr.t[-1]) for tr in runs.values())
    times = np.linspace(t0, t1, frames)

    def moving(tk: float) -> list[Any]:
        """Hull and body axes of every run at time tk (its row at or before tk)."""
        traces = []
        for tr in runs.values():
            i = int(np.clip(np.searchsorted(tr.t, tk, side="right") - 1, 0, len(tr) - 1))
            c = tr.position[i]
            rot = rotation_matrices(tr.state[i : i + 1, 3:6])[0]
            tail, nose = c - 0.5 * scale * rot[:, 0], c + 0.5 * scale * rot[:, 0]
            traces.append(go.Scatter3d(x=[tail[0], nose[0]], y=[tail[1], nose[1]],
                                       z=[tail[2], nose[2]], mode="lines",
                                       line={"color": "#404040", "width": 9},
                                       showlegend=False, hoverinfo="skip"))  # fmt: skip
            for axis, colour in enumerate(("red", "green", "blue")):
                tip = c + 0.45 * scale * rot[:, axis]
                traces.append(go.Scatter3d(x=[c[0], tip[0]], y=[c[1], tip[1]], z=[c[2], tip[2]],
                                           mode="lines", line={"color": colour, "width": 5},
                                           showlegend=False, hoverinfo="skip"))  # fmt: skip
        return traces

    colours = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
    paths = [
        go.Scatter3d(x=tr.position[:, 0], y=tr.position[:, 1], z=tr.position[:, 2],
                     mode="lines", name=label, line={"color": colours[k % 6], "width": 4},
                     customdata=tr.t, hovertemplate="t = %{customdata:.2f} s<br>"
                     "x %{x:.2f} m, y %{y:.2f} m, z %{z:.2f} m<extra>" + label + "</extra>")
        for k, (label, tr) in enumerate(runs.items())
    ]  # fmt: skip
    first = moving(times[0])
    moving_ids = list(range(len(paths), len(paths) + len(first)))
    fig = go.Figure(
        data=paths + first,
        frames=[go.Frame(data=moving(tk), traces=moving_ids, name=f"{tk:.2f}") for tk in times],
    )
    lo, hi = _box(allpos, 0.6 * scale)
    steps = [
        {"method": "animate", "label": f"{tk:.1f}",
         "args": [[f"{tk:.2f}"], {"mode": "immediate", "frame": {"duration": 0, "redraw": True},
                                  "transition": {"duration": 0}}]}
        for tk in times
    ]  # fmt: skip
    play = {"frame": {"duration": max(20, round(1000 * (t1 - t0) / frames)), "redraw": True},
            "fromcurrent": True, "transition": {"duration": 0}}  # fmt: skip
    fig.update_layout(
        title=title,
        scene={
            "xaxis": {"title": {"text": "x north (m)"}, "range": [lo[0], hi[0]]},
            "yaxis": {"title": {"text": "y east (m)"}, "range": [lo[1], hi[1]]},
            "zaxis": {"title": {"text": "z down (m)"}, "range": [hi[2], lo[2]]},
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", (hi - lo) / float(np.max(hi - lo)), strict=True)),
        },
        sliders=[{"steps": steps, "currentvalue": {"prefix": "t (s) = "}, "pad": {"t": 30}}],
        updatemenus=[{"type": "buttons", "showactive": False, "x": 0.0, "y": 0.0,
                      "xanchor": "left", "yanchor": "top",
                      "buttons": [{"label": "play", "method": "animate", "args": [None, play]},
                                  {"label": "pause", "method": "animate",
                                   "args": [[None], {"mode": "immediate",
                                                     "frame": {"duration": 0}}]}]}],
        margin={"l": 0, "r": 0, "t": 40 if title else 10, "b": 0},
        height=600,
    )  # fmt: skip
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
        estimate +- sigma std (shaded); angles in degrees, continuous (the
        truth's roll, pitch and yaw by :func:`continuous_euler`, the estimate
        on the truth's branch), rates in deg/s.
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
    if names[3:6] == ["phi", "theta", "psi"]:  # the angles drawn continuous, as plot_trajectory
        truth = np.array(truth, dtype=float)
        truth[:, 3:6] = continuous_euler(truth[:, 3:6])[0]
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
    for col in range(cols):  # the lowest panel shown in each column carries the time axis
        shown_rows = [r for r in range(rows) if r * cols + col < len(idx)]
        if shown_rows:
            ax = axes[shown_rows[-1], col]
            ax.tick_params(labelbottom=True)
            ax.set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig
