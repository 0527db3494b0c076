"""The estimate-against-truth figure: one panel per state, the band where the filter says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uv_casadi import VehicleModel
from uv_casadi.closedloop import ClosedLoopResult, ExtendedKalmanFilter, Plant, run_closed_loop
from uv_casadi.plotting import plot_estimate


@pytest.fixture(scope="module")
def result(full_model: VehicleModel) -> ClosedLoopResult:
    plant = Plant(full_model.params, current=(0.2, 0.0, 0.0), dt=0.05)
    return run_closed_loop(plant, "default", ExtendedKalmanFilter(full_model),
                           [2.0, 2.0, 2.5, 2.5], 3.0, seed=1)  # fmt: skip


def test_every_state_has_its_panel_with_truth_estimate_and_band(
    result: ClosedLoopResult, tmp_path: Path
) -> None:
    path = tmp_path / "estimate.png"
    fig = result.plot(path, title="run")
    assert path.is_file() and path.stat().st_size > 0
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 14
    psi = panels[result.state_names.index("psi")]
    assert psi.get_ylabel() == "psi (deg)"
    truth_line, estimate_line = psi.get_lines()
    shown = np.degrees(result.truth[:, 5] + result.error()[:, 5])
    np.testing.assert_allclose(np.asarray(truth_line.get_ydata()), np.degrees(result.truth[:, 5]),
                               rtol=1e-12, atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(np.asarray(estimate_line.get_ydata()), shown, rtol=1e-12,
                               atol=1e-12)  # fmt: skip
    # the band is the estimate +- 2 sigma
    band = np.asarray(psi.collections[0].get_paths()[0].vertices, dtype=float)
    upper = shown + np.degrees(2 * result.std()[:, 5])
    assert np.max(band[:, 1]) == pytest.approx(np.max(upper), rel=1e-9)


def test_a_subset_of_states(result: ClosedLoopResult) -> None:
    fig = plot_estimate(result, states=["current_north", "current_east", 6], sigma=3.0)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_ylabel() for ax in panels] == [
        "current_north (m/s)", "current_east (m/s)", "u (m/s)",
    ]  # fmt: skip
