"""Trajectory: columns, wrapping, the CSV contract, atomic writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uv_casadi import InputError, Trajectory, simulate
from uv_casadi.files import atomic_path
from uv_casadi.simulation import wrap_angle

HEADER = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,f1,f2,f3,f4"


@pytest.fixture(scope="module")
def traj(models: dict) -> Trajectory:
    return simulate(models[("restoring", "quaternion")], [14, 21, 33, 22], t_final=3.0)


def test_columns_by_name(traj: Trajectory) -> None:
    assert traj.names[:17] == tuple(HEADER.split(","))
    np.testing.assert_array_equal(traj["psi"], traj.state[:, 5])
    np.testing.assert_array_equal(traj["f3"], traj.thrust[:, 2])
    assert traj.eta.shape == (301, 6) and traj.nu.shape == (301, 6)
    with pytest.raises(KeyError, match="no column 'speed'"):
        traj["speed"]


def test_angles_wrapped() -> None:
    a = wrap_angle([np.pi, -np.pi, 3 * np.pi, 0.5, -7.0])
    np.testing.assert_allclose(a, [np.pi, np.pi, np.pi, 0.5, -7.0 + 2 * np.pi], atol=1e-15)
    t = Trajectory(t=[0.0], state=np.full((1, 12), 4.0), thrust=np.zeros((1, 4)))
    assert -np.pi < t["phi"][0] <= np.pi and t["x"][0] == 4.0


def test_csv_round_trip_is_exact(traj: Trajectory, tmp_path: Path) -> None:
    path = traj.to_csv(tmp_path / "run.csv")
    assert path.read_text().splitlines()[0].startswith(HEADER)
    again = Trajectory.from_csv(path)
    np.testing.assert_array_equal(again.to_array(), traj.to_array())
    assert len(path.read_text().splitlines()) == len(traj) + 1
    assert path.stat().st_mode & 0o044 == 0o044  # readable by others, as any file


def test_extra_columns_follow(tmp_path: Path) -> None:
    t = Trajectory(t=[0.0, 1.0], state=np.zeros((2, 12)), thrust=np.ones((2, 4)),
                   extra={"f1_actual": [0.0, 0.5]})  # fmt: skip
    t.to_csv(tmp_path / "e.csv")
    head = (tmp_path / "e.csv").read_text().splitlines()[0]
    assert head == HEADER + ",f1_actual"
    np.testing.assert_array_equal(Trajectory.from_csv(tmp_path / "e.csv")["f1_actual"], [0, 0.5])


def test_from_csv_errors(tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("t,x\n0,1\n")
    with pytest.raises(InputError, match="missing columns"):
        Trajectory.from_csv(p)
    with pytest.raises(InputError, match="cannot read"):
        Trajectory.from_csv(tmp_path / "absent.csv")


def test_shapes_validated() -> None:
    with pytest.raises(InputError, match="state"):
        Trajectory(t=[0.0, 1.0], state=np.zeros((2, 11)), thrust=np.zeros((2, 4)))
    with pytest.raises(InputError, match="increasing"):
        Trajectory(t=[0.0, 0.0], state=np.zeros((2, 12)), thrust=np.zeros((2, 4)))


def test_write_is_whole_or_nothing(tmp_path: Path) -> None:
    dest = tmp_path / "out.csv"
    dest.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_path(dest) as tmp:
        tmp.write_text("partial")
        raise RuntimeError("interrupted")
    assert dest.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_summary(traj: Trajectory) -> None:
    s = traj.summary()
    assert s["t_final"] == pytest.approx(3.0)
    assert s["speed"] == pytest.approx(np.linalg.norm(traj.nu[-1, :3]))
