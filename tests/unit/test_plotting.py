"""Figures: headless, with body frames along the 3-D path, written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mpl_toolkits.mplot3d.art3d import Line3D

from uv_casadi import InputError, Trajectory, VehicleModel, simulate
from uv_casadi.plotting import plot_comparison, rotation_matrices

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
    trajs = {
        name: simulate(models[(name, "quaternion")], [14, 14, 22, 22], t_final=3.0)
        for name in ("ideal", "restoring")
    }
    fig = plot_comparison(trajs)
    legend = fig.axes[0].get_legend()
    assert legend is not None and len(legend.get_texts()) == 2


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
