"""Refusals before solving: what the vehicle can never do, with the physical reason.

:func:`check_request` raises :class:`~uv_casadi.errors.InfeasibleRequestError`
where a quick bound shows that no plan exists: one-way thrust without drag,
a target beyond the reach of the thrust limits (the planner's and the
vehicle's, intersected), a start, target or waypoint outside the depth
window or inside an obstacle, a pitch beyond the transcription's range.
Each uses the numbers of the solve's vehicle (the problem of
:meth:`~uv_casadi.ocp.problem.PlanProblem.for_vehicle`): its mass, thrust
bounds, weight and buoyancy, hull radius.
The checks are sufficient for infeasibility, not necessary: a request they
pass may still have no plan, which the solver then reports.

:func:`one_way_reason` explains, with the vehicle's numbers, why one-way
thrust makes a manoeuvre hard (for the message of an infeasible solve).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InfeasibleRequestError
from ..simulation.results import wrap_angle
from .problem import PITCH_LIMIT, PlanProblem
from .request import PlanRequest

__all__ = ["check_request", "one_way_reason", "reach"]


def reach(problem: PlanProblem, t_max: float) -> float:
    """Farthest distance (m) from rest to rest in ``t_max`` (s) with the thrust limits.

    Bang-bang surge with every thruster at its largest thrust either way
    and no drag: ``F / m * T^2 / 4`` with ``F`` the total thrust (N) and
    ``m`` the rigid-body mass (kg), both of the problem's vehicle.  Drag and
    turning only shorten it.
    """
    f_total = float(np.sum(np.maximum(np.abs(problem.thrust_min), np.abs(problem.thrust_max))))
    return f_total / problem.params.mass * t_max**2 / 4


def check_request(problem: PlanProblem, request: PlanRequest) -> None:
    """Refuse, with the reason, what the vehicle can never do (before solving).

    Parameters
    ----------
    problem : PlanProblem
    request : PlanRequest

    Raises
    ------
    InfeasibleRequestError
        With the reason in words (and the numbers).
    """
    opts = problem.options
    model = problem.euler_model
    p = problem.params
    terms = set(model.terms)
    start, target = request.x0, request.target
    f_min = problem.thrust_min
    dist = float(np.linalg.norm(target[0:3] - start[0:3]))
    t_max = opts.t_bounds[1] if opts.free_time else opts.t_final
    at_rest = np.allclose(start[6:], 0) and np.allclose(opts.end_velocity, 0)
    # surge speed of a drag-free, Coriolis-free, neutral vehicle can only grow
    # with one-way thrust: u' = sum(f) / m >= 0
    monotone = (
        not ({"damping", "coriolis", "added_mass", "current"} & terms)
        and np.all(f_min >= 0)
        and (("restoring" not in terms) or p.weight == p.buoyancy_force)
    )
    if monotone and at_rest:
        tol = opts.end_speed_tolerance
        turn = float(np.max(np.abs(wrap_angle(target[3:6] - start[3:6]))))
        if tol == 0 and (dist > opts.target_tolerance[0] or turn > opts.target_tolerance[1]):
            raise InfeasibleRequestError(
                f"with one-way thrust (all f >= {f_min.min():g} N) and no drag "
                f"({model.name} model) the surge speed can only grow: any thrust, "
                "even to turn, leaves the vehicle moving, so it cannot end at rest "
                "anywhere but where it started. Allow reverse thrust, an end-speed "
                "tolerance, or use the full model"
            )
        if dist > tol * t_max + opts.target_tolerance[0]:
            raise InfeasibleRequestError(
                f"with one-way thrust (all f >= {f_min.min():g} N) and no drag "
                f"({model.name} model) the surge speed can only grow, so to end "
                f"below {tol:g} m/s the vehicle must never go faster: it covers at most "
                f"{tol * t_max:.3g} m in {t_max:g} s, not the {dist:.3g} m asked"
            )
    # how far can it go at all? bang-bang surge from rest to rest, no drag
    f_total = float(np.sum(np.maximum(np.abs(f_min), np.abs(problem.thrust_max))))
    if at_rest and f_total > 0:
        farthest = reach(problem, t_max)
        if dist > farthest:
            raise InfeasibleRequestError(
                f"too far for the thrust: {dist:.3g} m from rest to rest in {t_max:g} s needs "
                f"more than the {f_total:g} N of total thrust can give (at most "
                f"{farthest:.3g} m even without drag)"
            )
    if opts.depth_window is not None:
        zl, zh = opts.depth_window
        named = [("start", start[2]), ("target", target[2])]
        named += [(f"waypoint {i + 1}", w[2]) for i, w in enumerate(request.waypoints)]
        for name, z in named:
            if not zl <= z <= zh:
                raise InfeasibleRequestError(
                    f"the {name} depth {z:g} m is outside the depth window [{zl:g}, {zh:g}] m"
                )
    hull = problem.hull_clearance
    for i, ob in enumerate(request.obstacles):
        points = [("start", start[0:3]), ("target", target[0:3])]
        points += [(f"waypoint {j + 1}", w) for j, w in enumerate(request.waypoints)]
        for name, pt in points:
            if np.linalg.norm(pt - ob[:3]) < ob[3] + hull:
                raise InfeasibleRequestError(
                    f"the {name} lies within obstacle {i + 1} (centre {ob[:3].tolist()}, "
                    f"radius {ob[3]:g} m, plus {hull:g} m of hull and clearance)"
                )
    if abs(target[4]) >= PITCH_LIMIT or abs(start[4]) >= PITCH_LIMIT:
        raise InfeasibleRequestError(
            f"pitch targets beyond {math.degrees(PITCH_LIMIT):g} deg are outside the "
            "planner's Euler-angle range"
        )


def one_way_reason(problem: PlanProblem) -> str:
    """Why one-way thrust makes a manoeuvre hard, with this vehicle's numbers ('' if not)."""
    if np.any(problem.thrust_min < 0):
        return ""
    opts = problem.options
    model = problem.model
    p = problem.params
    text = (
        "; with one-way thrust every moment to pitch or turn comes with forward thrust, "
        "and nothing but drag slows the vehicle down"
    )
    if "damping" in model.terms and p.cd_axial > 0:
        inertia = float(model.parametric.mass_matrix(problem.p)[0, 0])  # m + added mass
        drag = p.axial_drag_coefficient
        v_end = opts.end_speed_tolerance + abs(float(opts.end_velocity[0]))
        if 0 < v_end < 1:
            coast = inertia / drag * math.log(1.0 / v_end)
            text += (
                f" (coasting from 1 m/s down to {v_end:g} m/s takes {coast:.1f} m), so "
                "a depth or heading change close ahead, or a turn on the spot, may be "
                "out of reach"
            )
    return text + ": allow reverse thrust, more room or time, or a larger end-speed tolerance"
