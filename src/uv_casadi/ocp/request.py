"""One planning request: the start state, the target and the positions of a solve.

:class:`PlanRequest` is what :meth:`~uv_casadi.ocp.Planner.solve` is asked,
checked against the planner's options (as many obstacles and waypoints as
it was built for) and converted: the start state ``x0`` as a full 12-state,
the target's yaw taken modulo 2 pi towards the start heading.  Its
:attr:`~PlanRequest.parameters` begin the NLP's parameter vector (the
vehicle's numbers ``p`` follow them, see
:meth:`uv_casadi.ocp.transcription.Transcription.parameters`).

:func:`resolve_x0` takes the start state under its name, ``x0``, or under
the old keyword ``start`` (deprecated).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..simulation.results import wrap_angle
from ..validation import check_pose_or_state, check_vector
from .options import PlanOptions

__all__ = [
    "UNSET",
    "PlanRequest",
    "obstacle_array",
    "request_size",
    "resolve_x0",
    "start_state",
    "target_pose",
    "waypoint_array",
]

POSE = "[x, y, z, phi, theta, psi]"


class _Unset:
    """The default of a deprecated keyword: not given."""

    def __repr__(self) -> str:
        return "<not given>"


UNSET: Any = _Unset()
"""Marks the deprecated keyword ``start`` as not given (``None`` is a valid start)."""


def resolve_x0(x0: Any, start: Any, *, stacklevel: int = 3) -> Any:
    """The start state given as ``x0``, or as the deprecated keyword ``start``.

    Parameters
    ----------
    x0 : Any
        The start state (see :meth:`~uv_casadi.ocp.Planner.solve`).
    start : Any
        The same under its old name; :data:`UNSET` when not given.
    stacklevel : int
        Of the :class:`DeprecationWarning`, pointing at the caller's caller.

    Raises
    ------
    InputError
        When both are given.
    """
    if start is UNSET:
        return x0
    if x0 is not None:
        raise InputError("start", "is the old name of x0: give x0 only")
    warnings.warn(
        "the keyword start= is deprecated (it will be removed in the next release): "
        "give the start state as x0=",
        DeprecationWarning,
        stacklevel=stacklevel,
    )
    return start


def _positions(name: str, value: Any, count: int, what: str) -> np.ndarray:
    """``count`` rows of ``len(what)`` finite numbers (m), as an array (count, len(what))."""
    width = len(what.split(","))
    if count:
        detail = f"({what}) for each of the {count} {name} the planner was built for"
    else:
        detail = f"(the planner was built for no {name})"
    arr = check_vector(name, value, count * width, unit="m", what=detail)
    return arr.reshape(count, width)


def start_state(x0: Any) -> np.ndarray:
    """The start as the 12-state (a pose at rest is padded with zero velocities); shape (12,)."""
    return check_pose_or_state("x0", x0)


def target_pose(target: Any, x0: np.ndarray) -> np.ndarray:
    """The target pose (m, rad), angles wrapped, the yaw within pi of ``x0``'s; shape (6,)."""
    tgt = check_vector("target", target, 6, unit="m, rad", what=POSE).copy()
    tgt[3:6] = wrap_angle(tgt[3:6])
    tgt[5] = x0[5] + wrap_angle(tgt[5:6] - x0[5:6])[0]  # yaw modulo 2 pi
    return tgt


def obstacle_array(obstacles: Any, count: int) -> np.ndarray:
    """``count`` spheres (x, y, z, r) (m), radii positive; shape (count, 4)."""
    obs = _positions("obstacles", obstacles, count, "x, y, z, r")
    if np.any(obs[:, 3] <= 0):
        raise InputError("obstacles", f"must have positive radii, got {obs[:, 3].tolist()} m")
    return obs


def waypoint_array(waypoints: Any, count: int) -> np.ndarray:
    """``count`` positions (x, y, z) (m); shape (count, 3)."""
    return _positions("waypoints", waypoints, count, "x, y, z")


def request_size(options: PlanOptions) -> int:
    """Length of a request's :attr:`~PlanRequest.parameters`: 12 + 6 + 4 k + 3 j.

    With ``k`` obstacles and ``j`` waypoints (the options' counts).
    """
    return 12 + 6 + 4 * options.obstacles + 3 * len(options.waypoints)


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """A request, checked and converted.

    Attributes
    ----------
    x0 : numpy.ndarray, shape (12,)
        Start state [x, y, z, phi, theta, psi, u, v, w, p, q, r] (m, rad,
        m/s, rad/s).
    target : numpy.ndarray, shape (6,)
        Target pose (m, rad), its angles wrapped and its yaw within pi of
        the start heading.
    obstacles : numpy.ndarray, shape (k, 4)
        Sphere centres and radii (m).
    waypoints : numpy.ndarray, shape (j, 3)
        Waypoint positions (m).
    """

    x0: np.ndarray
    target: np.ndarray
    obstacles: np.ndarray
    waypoints: np.ndarray

    @classmethod
    def create(
        cls,
        options: PlanOptions,
        target: Any,
        x0: Any = None,
        obstacles: Any = (),
        waypoints: Any = (),
    ) -> PlanRequest:
        """Check and convert a request for a planner with these ``options``.

        Parameters
        ----------
        options : PlanOptions
        target : 6 floats
            Target pose [x, y, z, phi, theta, psi] (m, rad).
        x0 : 6 or 12 floats, optional
            A pose at rest, or a full state; at rest at the origin by default.
        obstacles : sequence of (x, y, z, r)
            One per obstacle of the options (m), radii positive.
        waypoints : sequence of (x, y, z)
            One per waypoint fraction of the options (m).

        Raises
        ------
        InputError
            Naming the argument that is wrong.
        """
        start = start_state(x0)
        tgt = target_pose(target, start)
        obs = obstacle_array(obstacles, options.obstacles)
        wps = waypoint_array(waypoints, len(options.waypoints))
        for arr in (start, tgt, obs, wps):
            arr.setflags(write=False)
        return cls(x0=start, target=tgt, obstacles=obs, waypoints=wps)

    @property
    def parameters(self) -> np.ndarray:
        """The request's part of the NLP's parameters, [x0 (12), target (6), obstacles (4 k),
        waypoints (3 j)], shape (:func:`request_size`,)."""
        return np.concatenate(
            [self.x0, self.target, self.obstacles.reshape(-1), self.waypoints.reshape(-1)]
        )
