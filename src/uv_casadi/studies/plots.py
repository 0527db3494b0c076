"""Figures of a sweep's rows: the spread of the final pose, and an outcome against the inputs.

Both take the results table (``pandas.read_parquet(out)`` or
:meth:`~uv_casadi.studies.SweepResult.table`) and return a
:class:`matplotlib.figure.Figure` (shown as an image in a notebook, written
with :func:`uv_casadi.plotting.save_figure`).  Angles are SI (radians) in the
table and degrees on the axes.  Failed cases (status other than ``"ok"``) are
left out and counted in the title.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["plot_final_pose", "plot_sensitivity"]

POSE = (
    ("final_x", "x (m)", 1.0), ("final_y", "y (m)", 1.0), ("final_z", "z, down (m)", 1.0),
    ("final_phi", "roll (deg)", 180 / np.pi), ("final_theta", "pitch (deg)", 180 / np.pi),
    ("final_psi", "yaw (deg)", 180 / np.pi),
)  # fmt: skip


UNITS = {
    "final_x": "m", "final_y": "m", "final_z": "m", "final_u": "m/s", "final_v": "m/s",
    "final_w": "m/s", "final_p": "rad/s", "final_q": "rad/s", "final_r": "rad/s", "speed": "m/s",
    "max_depth": "m", "distance": "m", "energy": "J", "effort": "N^2 s",
}  # fmt: skip
"""The units of the outcome columns that are not angles."""


def _ok_rows(table: Any, needed: Sequence[str]) -> tuple[Any, int]:
    missing = [c for c in needed if c not in getattr(table, "columns", ())]
    if missing:
        raise InputError(
            "table", f"must have the columns {missing} (record final_pose), got {list(table)}"
        )
    ok = table["status"] == "ok" if "status" in table.columns else np.ones(len(table), bool)
    return table[ok], int(len(table) - int(np.sum(ok)))


def plot_final_pose(table: Any, *, bins: int = 30, title: str | None = None) -> Figure:
    """Histograms of the final position and attitude over the cases.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep's rows with the ``final_pose`` outcome.
    bins : int, optional
        Bins per histogram.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        2 x 3 panels (x, y, z in m; roll, pitch, yaw in degrees), each with
        its mean and standard deviation.
    """
    from ..plotting import _new_figure

    rows, failed = _ok_rows(table, [c for c, _, _ in POSE])
    fig = _new_figure((11.0, 5.6))
    axes = fig.subplots(2, 3)
    for ax, (col, label, scale) in zip(axes.flat, POSE, strict=True):
        v = np.asarray(rows[col], dtype=float) * scale
        ax.hist(v, bins=bins, color="tab:blue", alpha=0.8)
        ax.axvline(v.mean(), color="k", lw=1)
        ax.set_xlabel(label)
        ax.set_title(f"mean {v.mean():.3g}, sd {v.std(ddof=1) if v.size > 1 else 0:.2g}",
                     fontsize=9)  # fmt: skip
    for ax in axes[:, 0]:
        ax.set_ylabel("cases")
    head = title or "final pose"
    fig.suptitle(f"{head}: {len(rows)} cases" + (f" ({failed} failed, left out)" if failed else ""))
    return fig


def plot_sensitivity(
    table: Any, inputs: Sequence[str], outcome: str, *, title: str | None = None
) -> Figure:
    """An outcome against each input, one scatter per input, with its correlation.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep's rows.
    inputs : sequence of str
        Input columns (``"hydrodynamics.cd_axial"``).
    outcome : str
        An outcome column (``"final_x"``); angles (``final_phi`` ...,
        ``max_pitch``, ``max_roll``) are drawn in degrees.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..plotting import _new_figure

    inputs = list(inputs)
    if not inputs:
        raise InputError("inputs", "must name at least one input column")
    rows, failed = _ok_rows(table, [*inputs, outcome])
    angle = outcome in ("final_phi", "final_theta", "final_psi", "max_pitch", "max_roll")
    y = np.asarray(rows[outcome], dtype=float) * (180 / np.pi if angle else 1.0)
    fig = _new_figure((3.6 * len(inputs) + 0.4, 3.4))
    axes = np.atleast_1d(fig.subplots(1, len(inputs), sharey=True))
    for ax, name in zip(axes, inputs, strict=True):
        x = np.asarray(rows[name], dtype=float)
        ax.scatter(x, y, s=6, alpha=0.6)
        r = np.corrcoef(x, y)[0, 1] if x.std() > 0 and y.std() > 0 else float("nan")
        ax.set_xlabel(name)
        ax.set_title(f"r = {r:.2f}", fontsize=9)
    axes[0].set_ylabel(outcome + (" (deg)" if angle else f" ({UNITS[outcome]})" if outcome in UNITS
                                  else ""))  # fmt: skip
    head = title or f"{outcome} against the inputs"
    fig.suptitle(f"{head}: {len(rows)} cases" + (f" ({failed} failed, left out)" if failed else ""))
    return fig
