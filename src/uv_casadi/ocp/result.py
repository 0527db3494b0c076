"""What a solve returns: the plan, the solver's verdict, and the NLP solution behind it.

:class:`PlanResult` is the plan (a :class:`~uv_casadi.simulation.results.Trajectory`)
with the solver's status, cost and timing; its :attr:`~PlanResult.solution`
(a :class:`PlanSolution`) is the NLP's primal-dual point, public, from which
a later solve warm-starts (``solve(..., warm_start=result)``).
:func:`resimulation_error` checks a plan against a finer simulation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model.kinematics import rotation_matrices
from ..model.vehicle import VehicleModel
from ..simulation.results import Trajectory
from ..simulation.runner import simulate

__all__ = ["PlanResult", "PlanSolution", "resimulation_error"]


@dataclass(frozen=True, eq=False)
class PlanSolution:
    """The NLP's solution behind a plan: what a warm start needs.

    The arrays are read-only.

    Attributes
    ----------
    x : numpy.ndarray, shape (n_w,)
        The decision vector, stage by stage ``[x0, u0, ..., x_N (, T)]``
        (see :class:`uv_casadi.ocp.transcription.Layout`).
    lam_g : numpy.ndarray, shape (n_g,)
        Constraint multipliers (CasADi's sign convention: positive where an
        upper bound is active).
    lam_x : numpy.ndarray, shape (n_w,)
        Bound multipliers.
    g : numpy.ndarray, shape (n_g,)
        The constraint values at ``x``.
    parameters : numpy.ndarray, shape (n_p,)
        The NLP's parameters it was solved for: [x0 (12), target (6),
        obstacles (4 k), waypoints (3 j), p], ``p`` the vehicle's numbers
        (:meth:`uv_casadi.VehicleParams.to_vector`, the current among them).
    target : numpy.ndarray, shape (6,)
        The target pose (m, rad) as solved for (its yaw unwrapped towards the start).
    """

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    g: np.ndarray
    parameters: np.ndarray
    target: np.ndarray

    def __post_init__(self) -> None:
        for name in ("x", "lam_g", "lam_x", "g", "parameters", "target"):
            arr = np.array(getattr(self, name), dtype=float).reshape(-1)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)


@dataclass
class PlanResult:
    """A solved (or failed) plan.

    Attributes
    ----------
    trajectory : Trajectory
        States on the grid and the thrust profile (zero-order hold).
    success : bool
        The solver converged (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``)
        and the constraints hold to 1e-6.
    status : str
        The solver's return status (``Solve_Succeeded`` for the Newton corrector).
    iterations : int
    cost : float
        Objective (N^2 s for energy, s for time).
    solve_time : float
        Wall time of the solver call (s).
    max_violation : float
        Largest constraint violation at the returned point.
    t_final : float
        Duration (s) (optimised when the time is free).
    message : str
        In words: what happened.
    method : str
        What found it: ``ipopt``, ``fatrop``, or ``newton`` (a warm re-solve
        by the Newton corrector, :mod:`uv_casadi.ocp.corrector`).
    solution : PlanSolution or None
        The NLP's primal-dual point (None only for a result made by hand);
        pass the result as ``warm_start`` to start a solve from it.
    """

    trajectory: Trajectory
    success: bool
    status: str
    iterations: int
    cost: float
    solve_time: float
    max_violation: float
    t_final: float
    message: str
    method: str = ""
    solution: PlanSolution | None = field(default=None, repr=False)

    def plot(self, path: Any = None, **kwargs: Any) -> Any:
        """The plan's figure: :func:`uv_casadi.plotting.plot_plan` of :attr:`trajectory`.

        The target is the one solved for (when :attr:`solution` is there);
        pass ``obstacles=`` to draw them, ``thrust_bounds=`` to mark other
        bounds than the vehicle's.
        """
        from ..plotting import plot_plan

        if self.solution is not None:
            kwargs.setdefault("target", self.solution.target)
        return plot_plan(self.trajectory, path, **kwargs)

    def animate(self, path: Any = None, **kwargs: Any) -> Any:
        """The plan in motion: :meth:`Trajectory.animate` of :attr:`trajectory`.

        The target is the one solved for (when :attr:`solution` is there);
        pass ``obstacles=`` to draw them.
        """
        if self.solution is not None:
            kwargs.setdefault("target", self.solution.target)
        return self.trajectory.animate(path, **kwargs)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "success": self.success,
            "status": self.status,
            "iterations": self.iterations,
            "cost": self.cost,
            "solve_time_s": self.solve_time,
            "max_violation": self.max_violation,
            "t_final": self.t_final,
            "message": self.message,
            "method": self.method,
        }


def resimulation_error(
    model: VehicleModel, trajectory: Trajectory, factor: int = 10
) -> tuple[float, float]:
    """End error of a plan's thrusts re-simulated at a ``factor`` finer step.

    Parameters
    ----------
    model : VehicleModel
        The model to re-simulate with (any kinematics), with the compiled rollout.
    trajectory : Trajectory
        The plan: its first state and its thrusts (zero-order hold).
    factor : int
        Simulation steps per interval of the plan.

    Returns
    -------
    (float, float)
        Distance (m) between the re-simulated and the planned end position,
        and the angle (rad) between the end attitudes.  A large error means
        the plan's integration is too coarse for this model (an unstable
        hull amplifies it): raise ``substeps``.
    """
    h = float(trajectory.t[1] - trajectory.t[0])
    fine = simulate(model, np.repeat(trajectory.thrust[:-1], factor, axis=0), dt=h / factor,
                    x0=trajectory.state[0])  # fmt: skip
    end, want = fine.final_state, trajectory.state[-1]
    ra, rb = rotation_matrices(np.array([end[3:6], want[3:6]]))
    angle = float(np.arccos(np.clip((np.trace(ra.T @ rb) - 1) / 2, -1.0, 1.0)))
    return float(np.linalg.norm(end[:3] - want[:3])), angle
