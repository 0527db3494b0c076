"""Figures: headless, with body frames along the 3-D path, written atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import Bbox
from mpl_toolkits.mplot3d.art3d import Line3D

from uv_casadi import (
    PAPER_CASES,
    InputError,
    Trajectory,
    VehicleModel,
    VehicleParams,
    build_model,
    simulate,
)
from uv_casadi.plotting import (
    continuous_euler,
    plot_comparison,
    plot_plan,
    rotation_matrices,
    save_figure,
)

ROUNDING = 1e-15


def test_trajectory_figure(models: dict[tuple[str, str], VehicleModel], tmp_path: Path) -> None:
    traj = simulate(models[("restoring", "quaternion")], [14, 21, 33, 22], t_final=6.0)
    fig = traj.plot(tmp_path / "f.png", frames=6, title="case 2")
    png = (tmp_path / "f.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    ax3 = fig.axes[0]
    assert ax3.name == "3d"
    # path + (hull + 3 axes) per body frame
    assert len(ax3.lines) >= 1 + 4 * 6
    assert len(fig.axes) == 6  # 3-D + 5 time series
    assert "deg" in fig.axes[2].get_ylabel()


def test_comparison_figure(models: dict[tuple[str, str], VehicleModel]) -> None:
    """One quantity per panel (12 states, 4 thrusts), each run in its colour, a legend of them."""
    trajs = {
        name: simulate(models[(name, "quaternion")], [14, 14, 22, 22], t_final=3.0)
        for name in ("ideal", "restoring")
    }
    fig = plot_comparison(trajs)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["ideal", "restoring"]
    panels = [ax for ax in fig.axes if ax.name != "3d"]
    titles = [ax.get_title() for ax in panels]
    assert titles[:3] == ["x (m)", "y (m)", "z (m)"] and titles[3] == "roll (deg)"
    assert titles[-4:] == ["f1 (N)", "f2 (N)", "f3 (N)", "f4 (N)"] and len(panels) == 16
    for ax in panels:  # one line per run, in the run's colour
        colours = [line.get_color() for line in ax.lines if line.get_linestyle() == "-"]
        assert colours == ["tab:blue", "tab:orange"], ax.get_title()


def test_missing_folder_is_an_error_and_writes_nothing(
    models: dict[tuple[str, str], VehicleModel], tmp_path: Path
) -> None:
    traj = simulate(models[("ideal", "quaternion")], [0, 0, 0, 0], t_final=0.1)
    with pytest.raises(InputError, match="does not exist"):
        traj.plot(tmp_path / "nope" / "f.png")
    assert list(tmp_path.iterdir()) == []


# zyx Euler angles (rad) -> where the body x, y, z axes point in NED (north, east, down),
# from the geometry of each attitude, not from the rotation formula
KNOWN_ATTITUDES = {
    "level": ((0.0, 0.0, 0.0), ((1, 0, 0), (0, 1, 0), (0, 0, 1))),
    "yaw 90 deg: nose east": ((0.0, 0.0, np.pi / 2), ((0, 1, 0), (-1, 0, 0), (0, 0, 1))),
    "pitch 90 deg: nose up": ((0.0, np.pi / 2, 0.0), ((0, 0, -1), (0, 1, 0), (1, 0, 0))),
    "roll 90 deg: starboard down": ((np.pi / 2, 0.0, 0.0), ((1, 0, 0), (0, 0, 1), (0, -1, 0))),
    "yaw 90 then pitch 30 deg: east, climbing": (
        (0.0, np.pi / 6, np.pi / 2),
        ((0, np.cos(np.pi / 6), -0.5), (-1, 0, 0), (0, np.sin(np.pi / 6), np.cos(np.pi / 6))),
    ),
    "yaw 180 deg: nose south": ((0.0, 0.0, np.pi), ((-1, 0, 0), (0, -1, 0), (0, 0, 1))),
}
AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")  # body x, y, z in the figure


@pytest.mark.parametrize("attitude", list(KNOWN_ATTITUDES))
def test_rotation_of_a_known_attitude(attitude: str) -> None:
    """Column j of the body -> NED rotation is where body axis j points (an identity fails)."""
    angles, axes = KNOWN_ATTITUDES[attitude]
    rot = rotation_matrices(np.array([angles]))[0]
    np.testing.assert_allclose(rot, np.array(axes, dtype=float).T, rtol=0, atol=ROUNDING)


def test_rotations_are_proper_and_compose_as_zyx() -> None:
    """R(phi, theta, psi) = R(0, 0, psi) R(0, theta, 0) R(phi, 0, 0), orthogonal, det 1."""
    angles = np.random.default_rng(0).uniform(-3, 3, (10, 3))
    rot = rotation_matrices(angles)
    zero = np.zeros(10)
    yaw = rotation_matrices(np.column_stack([zero, zero, angles[:, 2]]))
    pitch = rotation_matrices(np.column_stack([zero, angles[:, 1], zero]))
    roll = rotation_matrices(np.column_stack([angles[:, 0], zero, zero]))
    np.testing.assert_allclose(rot, yaw @ pitch @ roll, rtol=0, atol=ROUNDING)
    np.testing.assert_allclose(rot @ rot.transpose(0, 2, 1), np.broadcast_to(np.eye(3), rot.shape),
                               rtol=0, atol=ROUNDING)  # fmt: skip
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, rtol=0, atol=ROUNDING)


def test_drawn_body_frames_point_along_the_attitude() -> None:
    """Heading east and climbing at 30 deg: the figure's red (body x) axis points east and up."""
    angles, axes = KNOWN_ATTITUDES["yaw 90 then pitch 30 deg: east, climbing"]
    state = np.zeros((3, 12))
    state[:, 1] = [0.0, 1.0, 2.0]  # moving east
    state[:, 3:6] = angles
    traj = Trajectory(t=np.arange(3.0), state=state, thrust=np.zeros((3, 4)))
    fig = traj.plot(frames=2)
    for colour, expected in zip(AXIS_COLOURS, axes, strict=True):
        lines = [ln for ln in fig.axes[0].lines if ln.get_color() == colour]
        assert len(lines) == len(traj)  # one per frame drawn: rows 0, 1, 2
        for line in lines:
            assert isinstance(line, Line3D)
            xs, ys, zs = (np.asarray(c, dtype=float) for c in line.get_data_3d())
            arrow = np.array([xs[1] - xs[0], ys[1] - ys[0], zs[1] - zs[0]])
            np.testing.assert_allclose(arrow / np.linalg.norm(arrow), expected,
                                       rtol=0, atol=ROUNDING)  # fmt: skip


# -- readable figures -------------------------------------------------------------------


def text_boxes(fig: Figure) -> list[tuple[str, Bbox]]:
    """Every label drawn (titles, axis labels, tick labels in view, legend texts), with its
    box on the canvas after a real draw."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    texts: list[Text] = [leg_text for leg in fig.legends for leg_text in leg.get_texts()]
    suptitle = fig.get_suptitle()
    texts += [t for t in fig.texts if t.get_text() == suptitle] if suptitle else []
    for ax in fig.axes:
        axes = [ax.xaxis, ax.yaxis, *([ax.zaxis] if hasattr(ax, "zaxis") else [])]
        for axis in axes:
            texts.append(axis.label)
            lo, hi = sorted(axis.get_view_interval())
            texts += [tick.label1 for tick in axis.get_major_ticks() if lo <= tick.get_loc() <= hi]
        texts += [ax.title, *ax.texts]
        legend = ax.get_legend()
        if legend is not None:
            texts += [*legend.get_texts(), legend.get_title()]
    return [(t.get_text(), t.get_window_extent(renderer)) for t in texts
            if t.get_visible() and t.get_text().strip()]  # fmt: skip


def overlapping_labels(fig: Figure) -> list[tuple[str, str]]:
    boxes = text_boxes(fig)
    return [
        (a, b)
        for i, (a, box_a) in enumerate(boxes)
        for b, box_b in boxes[i + 1 :]
        if min(box_a.x1, box_b.x1) - max(box_a.x0, box_b.x0) > 1
        and min(box_a.y1, box_b.y1) - max(box_a.y0, box_b.y0) > 1
    ]


def labels_cut_off(fig: Figure) -> list[str]:
    """The labels that reach past the figure's edge (drawn only in part)."""
    width, height = fig.bbox.width, fig.bbox.height
    return [text for text, box in text_boxes(fig)
            if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height]  # fmt: skip


@pytest.fixture(scope="module")
def paper_runs() -> dict[str, dict[str, Trajectory]]:
    """The paper's three cases in the three presets, 20 s: the runs of ``uv-casadi cases``."""
    return {
        case: {
            p: simulate(build_model(terms=p), thrust, t_final=20.0)
            for p in ("ideal", "restoring", "full")
        }
        for case, thrust in PAPER_CASES.items()
    }


def test_the_checks_find_overlapping_and_cut_labels() -> None:
    """The label checks can fail: two labels drawn on each other, one past the edge."""
    fig = Figure()
    ax = fig.add_subplot()
    ax.text(0.5, 0.5, "one label", transform=ax.transAxes)
    ax.text(0.52, 0.5, "another", transform=ax.transAxes)
    ax.text(0.98, 0.2, "cut at the right", transform=fig.transFigure)
    assert overlapping_labels(fig) == [("one label", "another")]
    assert labels_cut_off(fig) == ["cut at the right"]


@pytest.mark.slow
@pytest.mark.parametrize("case", list(PAPER_CASES))
def test_no_two_labels_overlap(paper_runs: dict[str, dict[str, Trajectory]], case: str) -> None:
    """The figures of ``uv-casadi cases`` (each run, and the comparison): no label on another."""
    runs = paper_runs[case]
    compare = plot_comparison(runs, title=case)
    assert overlapping_labels(compare) == [] and labels_cut_off(compare) == []
    for preset, traj in runs.items():
        for fig in (traj.plot(title=f"{case} {preset}"), traj.plot_3d(), traj.animate().figure):
            assert overlapping_labels(fig) == [], preset
            assert labels_cut_off(fig) == [], preset


def test_a_loop_is_continuous_in_pitch() -> None:
    """Pure pitch moment, ideal model: theta = alpha t^2 / 2 through the loop, past 90 deg.

    The stored Euler angles turn the pitch back at 90 deg and flip roll and yaw
    by 180 deg; the continuous angles follow the closed form, with the one
    change of branch where it passes 90 deg, at t = sqrt(pi / alpha).
    """
    params = VehicleParams()
    alpha = (params.thrust_matrix() @ np.array(PAPER_CASES["case1"]))[4] / params.Iyy
    traj = simulate(build_model(params, terms="ideal"), PAPER_CASES["case1"], t_final=6.0)
    stored = traj.state[:, 3:6]
    assert stored[:, 1].max() <= np.pi / 2 and np.ptp(stored[:, 0]) > 3.0  # the flip is there
    angles, flips = continuous_euler(stored)
    np.testing.assert_allclose(angles[:, 1], alpha * traj.t**2 / 2, rtol=0, atol=1e-8)
    assert angles[-1, 1] > np.radians(250)
    np.testing.assert_allclose(angles[:, [0, 2]], 0.0, rtol=0, atol=1e-8)
    (at,) = traj.t[flips]
    assert abs(at - np.sqrt(np.pi / alpha)) <= traj.dt
    # the same attitudes
    np.testing.assert_allclose(rotation_matrices(angles), rotation_matrices(stored),
                               rtol=0, atol=1e-12)  # fmt: skip


def test_a_turning_yaw_is_unwrapped(paper_runs: dict[str, dict[str, Trajectory]]) -> None:
    """Case 2 in the restoring model turns many times: the stored yaw saw-tooths, the drawn
    one does not (no jump above pi between samples, 0.1 rad here), and is the same attitude."""
    traj = paper_runs["case2"]["restoring"]
    stored = traj.state[:, 3:6]
    assert np.max(np.abs(np.diff(stored[:, 2]))) > np.pi  # wrapped
    angles, _ = continuous_euler(stored)
    assert np.max(np.abs(np.diff(angles, axis=0))) < 0.1
    assert angles[-1, 2] < -10 * np.pi  # over five turns to port
    np.testing.assert_allclose(rotation_matrices(angles), rotation_matrices(stored),
                               rtol=0, atol=1e-9)  # fmt: skip
    fig = traj.plot()
    yaw = next(line for line in fig.axes[2].lines if line.get_label() == "yaw")
    drawn = np.asarray(yaw.get_ydata(), dtype=float)
    assert np.max(np.abs(np.diff(drawn))) < np.degrees(0.1)


def legend_texts(ax: Axes) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None
    return [t.get_text() for t in legend.get_texts()]


def plan_like(thrust_scale: float) -> Trajectory:
    """A trajectory of smooth thrusts of about ``thrust_scale`` N (as a plan's)."""
    t = np.linspace(0.0, 20.0, 101)
    thrust = thrust_scale * np.column_stack([np.sin(t / 3 + k) for k in range(4)])
    state = np.zeros((len(t), 12))
    state[:, 0] = t / 2
    return Trajectory(t=t, state=state, thrust=thrust)


def test_thrust_axis_is_scaled_to_the_thrusts_with_the_bounds_marked() -> None:
    """Thrusts of 3 N under bounds of +-40 N: the axis spans the thrusts (not 80 N) and the
    legend names the bounds as off scale; thrusts reaching 38 N show the bounds in view."""
    small = plan_like(3.0)
    fig = plot_plan(small, thrust_bounds=(-40, 40))
    ax = fig.axes[-1]
    lo, hi = ax.get_ylim()
    assert np.ptp(small.thrust) < hi - lo < 1.5 * np.ptp(small.thrust)
    assert "bounds -40 / 40 N (off scale)" in legend_texts(ax)
    big = plan_like(38.0)
    ax = plot_plan(big, thrust_bounds=(-40, 40)).axes[-1]
    lo, hi = ax.get_ylim()
    assert lo < -40 and hi > 40 and hi - lo < 1.5 * np.ptp(big.thrust)
    bounds = [np.asarray(line.get_ydata(), dtype=float)[0] for line in ax.lines
              if line.get_label() == "bound"]  # fmt: skip
    assert bounds == [-40.0]  # the first bound line is labelled, both are drawn
    assert sum(1 for line in ax.lines if line.get_linestyle() == "--" and
               np.ptp(np.asarray(line.get_ydata(), dtype=float)) == 0) >= 2  # fmt: skip


def test_the_vehicle_s_bounds_are_marked_by_default(
    models: dict[tuple[str, str], VehicleModel],
) -> None:
    model = build_model(VehicleParams(thrust_min=-30.0, thrust_max=30.0), terms="restoring")
    traj = simulate(model, [1, 2, 3, 4], t_final=1.0)
    assert "bounds -30 / 30 N (off scale)" in legend_texts(traj.plot().axes[-1])


def box_sides(ax: Any) -> np.ndarray:
    return np.array([np.ptp(ax.get_xlim3d()), np.ptp(ax.get_ylim3d()), np.ptp(ax.get_zlim3d())])


def test_the_3d_box_is_fitted_to_what_it_shows(
    paper_runs: dict[str, dict[str, Trajectory]],
) -> None:
    """Case 2: the restoring path climbs 175 m, the ideal and full ones stay within 15 m.

    Each group of a size gets its own box, as large as its paths and the hulls
    drawn on them, at equal scale on the axes (the box's aspect is its sides').
    """
    runs = paper_runs["case2"]
    fig = plot_comparison(runs)
    boxes = [ax for ax in fig.axes if ax.name == "3d"]
    assert [ax.get_title() for ax in boxes] == ["ideal, full", "restoring"]
    for ax, group in zip(boxes, (("ideal", "full"), ("restoring",)), strict=True):
        extent = max(np.max(np.ptp(runs[k].position, axis=0)) for k in group)
        sides = box_sides(ax)
        assert extent < sides.max() < 1.3 * extent + 2.0, (group, sides, extent)
        aspect = np.asarray(ax.get_box_aspect(), dtype=float)
        np.testing.assert_allclose(aspect / aspect.max(),
                                   sides / sides.max(), rtol=1e-6, atol=0)  # fmt: skip


def test_the_estimate_figure_draws_a_turning_yaw_continuous() -> None:
    """Case 2 thrusts for 5 s: the true yaw wraps past -180 deg; its panel does not jump, and
    the estimate is drawn on the same branch (within a degree of the truth there)."""
    from uv_casadi.closedloop import ExtendedKalmanFilter, Plant, run_closed_loop

    full = build_model(terms="full")
    plant = Plant(full.params, dt=0.05)
    result = run_closed_loop(plant, "default", ExtendedKalmanFilter(full),
                             [14.0, 21.0, 33.0, 22.0], 5.0, seed=1)  # fmt: skip
    assert np.max(np.abs(np.diff(result.true_state[:, 5]))) > np.pi  # wrapped
    psi = result.plot(states=["psi"]).axes[0]
    truth_line, estimate_line = psi.get_lines()
    truth = np.asarray(truth_line.get_ydata(), dtype=float)
    estimate = np.asarray(estimate_line.get_ydata(), dtype=float)
    assert np.max(np.abs(np.diff(truth))) < 45.0 and truth[-1] < -180.0  # no 360 deg jump
    assert np.max(np.abs(estimate - truth)[len(truth) // 2 :]) < 1.0


def _pixels(png: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))


def test_a_png_drawn_once_is_savefig_s_pixels(
    models: dict[tuple[str, str], VehicleModel], tmp_path: Path
) -> None:
    """save_figure's PNG (one drawing, the layout at its start) has the very pixels of
    matplotlib's savefig (a dry run for the layout, then the drawing), and the figure keeps
    its canvas and resolution."""
    import io

    traj = simulate(models[("restoring", "quaternion")], [14, 21, 33, 22], t_final=4.0)
    fig = traj.plot(title="case 2")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    fig = traj.plot(title="case 2")  # a figure never drawn before, as a notebook's is
    canvas, dpi = fig.canvas, fig.dpi
    save_figure(fig, tmp_path / "f.png")
    assert fig.canvas is canvas and fig.dpi == dpi
    mine, theirs = _pixels((tmp_path / "f.png").read_bytes()), _pixels(buf.getvalue())
    assert mine.shape == theirs.shape == (round(8.5 * 110), round(14.0 * 110), 4)
    assert np.array_equal(mine, theirs)


def test_inline_display_shows_a_laid_out_figure_whole(
    models: dict[tuple[str, str], VehicleModel],
) -> None:
    """In Jupyter a constrained-layout figure is its whole PNG (no tight bounding box: the
    figure's size at its dpi, as save_figure writes it); a figure without a layout engine
    goes to the configured printer."""
    import base64
    from functools import partial

    from IPython.core.pylabtools import print_figure

    from uv_casadi import plotting
    from uv_casadi.plotting import _print_laid_out, plot_path

    traj = simulate(models[("restoring", "quaternion")], [14, 21, 33, 22], t_final=4.0)
    printer = partial(print_figure, fmt="png", base64=True, bbox_inches="tight")
    fig = traj.plot()
    shown = _pixels(
        base64.b64decode(_print_laid_out(printer, "png", {"bbox_inches": "tight"}, fig))
    )
    assert shown.shape == (round(8.5 * fig.dpi), round(14.0 * fig.dpi), 4)
    # against a figure never drawn before, as the one shown (a second drawing of a figure
    # moves a few pixels: constrained layout starts from the 3-D box's last position)
    assert np.array_equal(shown, _pixels(plotting._png_bytes(traj.plot(), fig.dpi)))
    alone = plot_path(traj)
    assert alone.get_layout_engine() is None
    assert _print_laid_out(printer, "png", {"bbox_inches": "tight"}, alone) == printer(alone)
