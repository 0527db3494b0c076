"""Figures of a sweep: the histograms hold every ok case, angles in degrees; failed cases out."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uv_casadi import InputError
from uv_casadi.studies import plot_final_pose, plot_sensitivity

pd = pytest.importorskip("pandas")


def table() -> Any:
    rng = np.random.default_rng(0)
    n = 50
    data: dict[str, Any] = {"case": np.arange(n), "cd": rng.uniform(0.2, 0.4, n)}
    data["status"] = ["ok"] * n
    for c in ("x", "y", "z", "phi", "theta", "psi"):
        data[f"final_{c}"] = rng.normal(0, 0.3, n)
    data["status"][3] = "nonfinite"
    data["final_x"] = 2 - 3 * data["cd"]
    return pd.DataFrame(data)


def test_final_pose_histograms_count_the_ok_cases_in_degrees() -> None:
    t = table()
    fig = plot_final_pose(t)
    axes = fig.axes
    assert len(axes) == 6
    counts = [sum(p.get_height() for p in ax.patches) for ax in axes]  # type: ignore[attr-defined]
    assert counts == [49] * 6  # the failed case left out
    assert fig.get_suptitle().endswith("(1 failed, left out)")
    pitch = axes[4]
    assert pitch.get_xlabel() == "pitch (deg)"
    ok = t[t["status"] == "ok"]
    mean = np.asarray(pitch.lines[0].get_xdata())[0]
    assert mean == pytest.approx(np.degrees(ok["final_theta"]).mean())


def test_sensitivity_shows_the_correlation() -> None:
    fig = plot_sensitivity(table(), ["cd"], "final_x")
    assert fig.axes[0].get_title() == "r = -1.00" and fig.axes[0].get_ylabel() == "final_x (m)"
    with pytest.raises(InputError, match="columns"):
        plot_sensitivity(table(), ["nope"], "final_x")
    with pytest.raises(InputError, match="at least one"):
        plot_sensitivity(table(), [], "final_x")
