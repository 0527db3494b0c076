"""The solvers of a transcription: IPOPT or FATROP, cold and warm, compiled or not.

:class:`NlpSolvers` builds CasADi's ``nlpsol`` for a
:class:`~uv_casadi.ocp.transcription.Transcription`: the cold solver at
once, the warm-start solver (the same NLP with the solver's warm-start
options) on first use, and the Newton corrector on the NLP's exact
derivatives on first use.  With ``compiled=True`` the NLP's functions and
derivatives are generated as C and compiled once, cached on disk
(:func:`uv_casadi.simulation.compiled.compile_nlp`); where no compiler works
the interpreter is used, with a :class:`~uv_casadi.errors.CompilerWarning`.

:func:`solver_status` and :func:`outcome_message` put a solve's outcome in words.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from ..errors import CompilationError, CompilerWarning
from ..simulation.compiled import compile_nlp
from .corrector import NewtonCorrector
from .options import PlanOptions
from .transcription import Transcription

__all__ = [
    "CONVERGED",
    "DERIVATIVES",
    "NlpSolvers",
    "cold_options",
    "outcome_message",
    "solver_status",
    "warm_options",
]

CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""The statuses of a converged solve."""

DERIVATIVES = ("nlp_grad", "nlp_jac_g", "nlp_hess_l")
"""The solver's functions the Newton corrector works on (a quasi-Newton IPOPT lacks the last)."""


def cold_options(solver: str, equality: np.ndarray, user: Mapping[str, Any]) -> dict[str, Any]:
    """The ``nlpsol`` options of a cold solve: quiet, 1000 iterations, then the user's.

    The multipliers of the NLP's parameters (``lam_p``) are not computed:
    nothing uses them, and the shooting steps declare the vehicle's numbers
    non-differentiable (:mod:`uv_casadi.ocp.transcription`).

    Parameters
    ----------
    solver : {"ipopt", "fatrop"}
    equality : numpy.ndarray of bool, shape (n_g,)
        Which constraints are equalities (FATROP's structure detection needs it).
    user : mapping
        The planner's ``solver_options``, applied last.
    """
    opts: dict[str, Any] = {"print_time": False, "calc_lam_p": False}
    if solver == "ipopt":
        opts.update({
            "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 1000,
            "ipopt.tol": 1e-8,
        })  # fmt: skip
    else:
        opts.update({
            "structure_detection": "auto", "equality": equality.tolist(),
            "fatrop.print_level": 0, "fatrop.max_iter": 1000,
        })  # fmt: skip
    opts.update(user)
    return opts


def warm_options(solver: str, cold: Mapping[str, Any], user: Mapping[str, Any]) -> dict[str, Any]:
    """The options of a warm re-solve from a previous primal (and dual) point.

    IPOPT restarts from the previous primal and dual point with a small
    barrier parameter; FATROP (no dual warm start) from the previous
    primal point with a small barrier parameter and bound push.  The
    user's options are applied last.
    """
    opts = dict(cold)
    if solver == "ipopt":
        opts.update({
            "ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": 1e-9,
            "ipopt.warm_start_bound_frac": 1e-9,
            "ipopt.warm_start_slack_bound_frac": 1e-9,
            "ipopt.warm_start_slack_bound_push": 1e-9,
            "ipopt.warm_start_mult_bound_push": 1e-9,
            "ipopt.mu_init": 1e-5,
        })  # fmt: skip
    else:
        opts.update({"fatrop.mu_init": 1e-3, "fatrop.bound_push": 1e-6})
    opts.update(user)
    return opts


class NlpSolvers:
    """CasADi solvers for one transcription.

    Parameters
    ----------
    transcription : Transcription
    options : PlanOptions
        ``solver``, ``compiled`` and ``solver_options`` are used.

    Warns
    -----
    CompilerWarning
        With ``compiled=True`` where no compiler works: the interpreter is used.
    """

    def __init__(self, transcription: Transcription, options: PlanOptions) -> None:
        self.transcription = transcription
        self.solver = options.solver
        self._user = dict(options.solver_options)
        nlp = transcription.nlp
        opts = cold_options(self.solver, transcription.equality, self._user)
        self.compiled_library: str | None = None
        cold: Any = None
        if options.compiled:
            try:
                library = compile_nlp(nlp, self.solver, opts)
                try:
                    cold = ca.nlpsol("planner", self.solver, str(library), opts)
                except RuntimeError as exc:  # a library from elsewhere, damaged, or foreign
                    raise CompilationError(f"cannot load {library}: {exc}") from exc
                self.compiled_library = str(library)
            except CompilationError as exc:
                warnings.warn(
                    f"compiled: {exc}; solving with CasADi's interpreter instead",
                    CompilerWarning,
                    stacklevel=4,
                )
        if cold is None:
            # one SX graph evaluates about twice as fast as MX for a small NLP, but
            # expanding a large one (many steps of the full model) takes minutes
            opts["expand"] = transcription.expand
            cold = ca.nlpsol("planner", self.solver, nlp, opts)
        self.cold: ca.Function = cold
        self._opts = opts
        self._warm: ca.Function | None = None
        self._corrector: NewtonCorrector | None = None
        self._corrector_tried = False

    @property
    def warm(self) -> ca.Function:
        """The same NLP with the warm-start options (built on first use).

        It shares the cold solver's functions and derivatives (CasADi's
        ``cache`` option: the same NLP, only the solver's options differ), so
        it is made in milliseconds, not by a second expansion and
        differentiation of the NLP.
        """
        if self._warm is None:
            opts = warm_options(self.solver, self._opts, self._user)
            source: Any = self.compiled_library or self.transcription.nlp
            if self.compiled_library:
                opts.pop("expand", None)
            else:
                opts["cache"] = {name: self.cold.get_function(name)
                                 for name in self.cold.get_function()}  # fmt: skip
            self._warm = ca.nlpsol("planner_warm", self.solver, source, opts)
        return self._warm

    @property
    def has_exact_derivatives(self) -> bool:
        """The solver has the gradient, constraint Jacobian and exact Lagrangian Hessian."""
        return set(DERIVATIVES) <= set(self.cold.get_function())

    @property
    def corrector(self) -> NewtonCorrector | None:
        """The Newton corrector on this NLP's exact derivatives (built on first use).

        None where there is none: no exact Hessian (a quasi-Newton IPOPT), or a
        KKT matrix that is not banded (a free duration couples every stage).
        The derivatives are the compiled library's when the NLP is compiled.
        """
        if not self._corrector_tried:
            self._corrector_tried = True
            if self.has_exact_derivatives:
                library = self.compiled_library
                if library:
                    grad, jac_g, hess_l = (ca.external(n, library) for n in DERIVATIVES)
                else:
                    grad, jac_g, hess_l = (self.cold.get_function(n) for n in DERIVATIVES)
                tr = self.transcription
                self._corrector = NewtonCorrector.try_build(
                    grad, jac_g, hess_l, tr.layout.stage_of_variable, tr.lbg, tr.ubg, tr.lbx, tr.ubx
                )
        return self._corrector


def solver_status(solver: str, stats: Mapping[str, Any]) -> str:
    """The solver's return status in IPOPT's words (``Solve_Succeeded``, ...).

    FATROP's success is reported as ``Solve_Succeeded``; its failures by
    its own status and CasADi's unified one.
    """
    if solver == "ipopt":
        return str(stats.get("return_status", "unknown"))
    if stats.get("success"):
        return "Solve_Succeeded"
    return (
        f"fatrop return status {stats.get('return_status')} "
        f"({stats.get('unified_return_status', 'unknown')})"
    )


def outcome_message(
    *,
    solver: str,
    method: str,
    status: str,
    success: bool,
    iterations: int,
    max_violation: float,
    newton_reason: str | None,
    one_way_reason: str,
) -> str:
    """What happened, in words.

    Parameters
    ----------
    solver : str
        The planner's solver.
    method : str
        What found the point: the solver or ``"newton"``.
    status : str
        :func:`solver_status` (``Solve_Succeeded`` for the corrector).
    success : bool
    iterations : int
        Solver iterations or Newton steps.
    max_violation : float
        Largest constraint violation.
    newton_reason : str or None
        Why the Newton corrector gave up, when it was tried and did.
    one_way_reason : str
        :func:`~uv_casadi.ocp.feasibility.one_way_reason`, appended to any failure
        (empty unless the thrust is one-way).
    """
    if success and method == "newton":
        return f"Newton corrector converged in {iterations} steps"
    if success:
        message = f"converged in {iterations} iterations"
        if newton_reason:
            message += f" (after the Newton corrector gave up: {newton_reason})"
        return message
    if status == "Infeasible_Problem_Detected":
        return (
            "infeasible: IPOPT found no thrust profile within the bounds that reaches the "
            "target in the time allowed (too far or too fast for the thrust, or blocked)"
        ) + one_way_reason
    return (
        f"not converged: {solver.upper()} status {status}, constraint violation {max_violation:.2e}"
    ) + one_way_reason
