"""Checks shared by the planner's tests: re-simulation, attitude error, KKT conditions."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from uv_casadi import Trajectory, VehicleModel, simulate
from uv_casadi.model.kinematics import rotation_matrices
from uv_casadi.ocp import Planner, PlanResult

D = np.radians
TARGET = [10, 5, 2, 0, 0, D(45)]
"""The reference target: (10, 5, 2) m, yaw 45 deg."""

POS_TOL = 0.01
"""m: re-simulated end position."""

ATT_TOL = D(0.5)
"""rad: re-simulated end attitude (geodesic)."""


def geodesic(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) between two attitudes given as Euler angles."""
    ra, rb = rotation_matrices(np.array([a, b]))
    return float(np.arccos(np.clip((np.trace(ra.T @ rb) - 1) / 2, -1, 1)))


def resimulate(model: VehicleModel, result: PlanResult, factor: int = 10) -> Trajectory:
    """The plan's thrusts simulated at a ``factor`` finer step from its first state."""
    traj = result.trajectory
    h = traj.t[1] - traj.t[0]
    profile = np.repeat(traj.thrust[:-1], factor, axis=0)
    return simulate(model, profile, dt=h / factor, x0=traj.state[0])


def params_for(model: VehicleModel, target: Sequence[float], *extra: float) -> np.ndarray:
    """The NLP parameters for a plan of ``model``'s vehicle from rest at the origin to
    ``target`` (then ``extra``, the obstacles and waypoints): the request's, then ``p``."""
    request = np.concatenate([np.zeros(12), np.array(target, dtype=float), np.array(extra)])
    return np.concatenate([request, model.p])


def kkt_error(
    planner: Planner,
    result: PlanResult,
    params: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> float:
    """First-order optimality of a plan, from the NLP's own graph (not the solver's functions).

    Stationarity of the Lagrangian, feasibility, and complementarity with
    multipliers of the right sign, all in one number (inf-norm).  ``bounds``
    are the variables' (lbx, ubx), by default the planner's own vehicle's.
    """
    tr = planner.transcription
    lbx, ubx = (tr.lbx, tr.ubx) if bounds is None else bounds
    nlp = tr.nlp
    lam = ca.MX.sym("lam", nlp["g"].size1())
    lagrangian = nlp["f"] + ca.dot(lam, nlp["g"])
    fn = ca.Function("kkt", [nlp["x"], nlp["p"], lam],
                     [ca.gradient(lagrangian, nlp["x"]), nlp["g"]])  # fmt: skip
    assert result.solution is not None
    w, lam_g, lam_x = result.solution.x, result.solution.lam_g, result.solution.lam_x
    grad, g = (np.asarray(v).ravel() for v in fn(w, params, lam_g))
    with np.errstate(invalid="ignore"):  # 0 * inf where a side has no bound
        errors = _kkt_terms(grad, g, w, lam_g, lam_x, tr.lbg, tr.ubg, lbx, ubx)
    return float(max(np.max(e, initial=0.0) for e in errors))  # NaN anywhere: NaN, and fails


def _kkt_terms(*a: np.ndarray) -> list[np.ndarray]:
    grad, g, w, lam_g, lam_x, lbg, ubg, lbx, ubx = a

    def side(lam: np.ndarray, slack: np.ndarray) -> np.ndarray:
        # a multiplier times its slack; a multiplier on a side with no bound is wrong
        return np.where(np.isfinite(slack), np.abs(lam * slack), np.abs(lam))

    return [
        np.abs(grad + lam_x),
        np.maximum(lbg - g, 0), np.maximum(g - ubg, 0),
        np.maximum(lbx - w, 0), np.maximum(w - ubx, 0),
        side(np.maximum(lam_g, 0), ubg - g), side(np.minimum(lam_g, 0), g - lbg),
        side(np.maximum(lam_x, 0), ubx - w), side(np.minimum(lam_x, 0), w - lbx),
    ]  # fmt: skip
