"""Newton corrector: a warm re-solve of the planner's NLP without an interior-point solver.

A plan for a nearby start or target lies close to the previous plan, and
its active set (which thrust bounds, obstacle and tolerance constraints hold
with equality) is usually the same.  The corrector fixes that active set and
applies Newton's method to the first-order (KKT) conditions of the NLP,

    grad f(w) + J(w)^T lam_g + lam_x = 0,   g_A(w) = b_A,   w_B = b_B,

from the previous primal-dual point (its states moved to the new start and
target) with the new parameters.  Because the decision
vector and the constraints are laid out stage by stage, the KKT matrix
ordered stage by stage is banded (half-bandwidth about 1.7 times a stage's
variables), so each step is one banded LU factorisation (LAPACK ``gbtrf``,
O(N) work; a step reuses it while the residual halves) on CasADi's exact
Hessian of the Lagrangian and constraint Jacobian (compiled when the planner
is).

The result is accepted only if it is a KKT point of the *full* NLP: the
residuals below ``tol``, every constraint and bound left out of the active
set satisfied, and every active multiplier of the right sign.  Otherwise
the caller falls back to the warm-started solver, so the corrector can make
a re-solve faster, never wrong.  Like IPOPT and FATROP it finds a local
solution; it does not check second-order conditions, which hold by
continuity along a path of minima that does not fold.

The linearised vehicle is not controllable in every direction (it has four
thrusters for six degrees of freedom), so the equality constraints' Jacobian
can be rank deficient at the end state; a regularisation of 1e-10 on the
multipliers' diagonal keeps the factorisation defined (the multipliers are
not unique there, the plan is).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dgbtrf as _gbtrf
from scipy.linalg.lapack import dgbtrs as _gbtrs

__all__ = ["CorrectorResult", "NewtonCorrector", "NotBandedError"]

REGULARISATION = 1e-10
"""Diagonal added (negative) to the multipliers' block of the KKT matrix."""

CHORD_CONTRACTION = 0.5
"""A step reuses the last factorisation (a simplified Newton step) while the
residual falls at least this much per step; otherwise the KKT matrix is
evaluated and factorised again."""

DIVERGENCE = 10.0
"""The corrector gives up when the residual grows this much over its start
(the new problem is too far from the previous plan: the solver takes over)."""

MAX_BANDWIDTH = 200
"""Beyond this half-bandwidth (e.g. a free final time couples every stage) there is no corrector."""


class NotBandedError(ValueError):
    """The KKT matrix, ordered stage by stage, is wider than :data:`MAX_BANDWIDTH`.

    Attributes
    ----------
    bandwidth : int
        Its half-bandwidth.
    """

    def __init__(self, bandwidth: int) -> None:
        super().__init__(f"KKT half-bandwidth {bandwidth} exceeds {MAX_BANDWIDTH}")
        self.bandwidth = bandwidth


@dataclass
class CorrectorResult:
    """Outcome of :meth:`NewtonCorrector.solve`.

    Attributes
    ----------
    success : bool
        A KKT point of the full NLP was found (within ``tol``).
    w, lam_g, lam_x : ndarray
        Primal point and multipliers (CasADi's sign convention: positive
        where an upper bound is active).
    cost : float
    iterations : int
        Newton steps taken.
    reason : str
        Why it was not accepted ('' on success).
    """

    success: bool
    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    cost: float
    iterations: int
    reason: str


_WORKER: tuple[int, ThreadPoolExecutor] | None = None


def _worker() -> ThreadPoolExecutor:
    """One background thread, shared by all correctors (created on first use, and again in
    a forked process, where the parent's thread does not exist)."""
    global _WORKER
    if _WORKER is None or _WORKER[0] != os.getpid():
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="uv_casadi_newton")
        _WORKER = (os.getpid(), pool)
    return _WORKER[1]


def _sides(lam: np.ndarray, tol: float) -> np.ndarray:
    """+1 where a multiplier marks the upper bound active, -1 the lower, 0 neither."""
    return np.where(lam > tol, 1, np.where(lam < -tol, -1, 0))


def _at_bound(
    side: np.ndarray, lam: np.ndarray, value: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Whether each constraint is closer to the bound its side names than its multiplier is
    to zero (an interior-point solution leaves slack * multiplier at about its barrier
    parameter: a small multiplier with a larger slack marks an inactive constraint)."""
    with np.errstate(invalid="ignore"):
        gap = np.where(side > 0, hi - value, np.where(side < 0, value - lo, np.inf))
    return np.abs(gap) < np.abs(lam)


class _Evaluator:
    """A CasADi Function called through buffers: no conversion per call."""

    def __init__(self, fn: ca.Function, inputs: list[np.ndarray]) -> None:
        self.fn = fn
        self.inputs = inputs
        self.outputs = [np.zeros(fn.sparsity_out(i).nnz()) for i in range(fn.n_out())]
        buf: Any
        buf, self._trigger = fn.buffer()
        for i, a in enumerate(inputs):
            buf.set_arg(i, a.data)
        for i, a in enumerate(self.outputs):
            buf.set_res(i, a.data)
        self._buf = buf  # the buffer holds the arrays' memory: keep both alive

    def __call__(self) -> list[np.ndarray]:
        self._trigger()
        return self.outputs


class NewtonCorrector:
    """Newton's method on the KKT conditions of a stage-wise NLP, banded.

    Parameters
    ----------
    grad : casadi.Function
        ``(x, p, lam_f, lam_g) -> (f, g, grad_gamma_x, grad_gamma_p)``
        (CasADi's ``nlp_grad``): the residuals, by one adjoint sweep.
    jac_g : casadi.Function
        ``(x, p) -> (g, jac_g_x)`` (``nlp_jac_g``).
    hess_l : casadi.Function
        ``(x, p, lam_f, lam_g) -> (..., hess)``: the Hessian of the
        Lagrangian last, full or its upper triangle (``nlp_hess_l``).
    stage_of_variable : ndarray of int, shape (n_w,)
        The stage each decision variable belongs to.
    lbg, ubg, lbx, ubx : ndarray
        Constraint and variable bounds.

    Raises
    ------
    NotBandedError
        When the KKT matrix is not banded enough for the corrector (see
        :data:`MAX_BANDWIDTH`); :meth:`try_build` returns None instead.
    ValueError
        When a constraint depends on no decision variable.
    """

    def __init__(
        self,
        grad: ca.Function,
        jac_g: ca.Function,
        hess_l: ca.Function,
        stage_of_variable: np.ndarray,
        lbg: np.ndarray,
        ubg: np.ndarray,
        lbx: np.ndarray,
        ubx: np.ndarray,
    ) -> None:
        n_w, n_g = int(jac_g.size1_in(0)), int(jac_g.size1_out(0))
        n_p = int(jac_g.size1_in(1))
        self.n_w, self.n_g = n_w, n_g
        self.lbg, self.ubg, self.lbx, self.ubx = lbg, ubg, lbx, ubx
        self._w = np.zeros(n_w)
        self._p = np.zeros(n_p)
        self._lam = np.zeros(n_g)
        self._one = np.ones(1)
        self._jac = _Evaluator(jac_g, [self._w, self._p])
        self._grad = _Evaluator(grad, [self._w, self._p, self._one, self._lam])
        self._hess = _Evaluator(hess_l, [self._w, self._p, self._one, self._lam])

        sp_j, sp_h = jac_g.sparsity_out(1), hess_l.sparsity_out(hess_l.n_out() - 1)
        jr, jc = (np.asarray(v, dtype=np.int64) for v in sp_j.get_triplet())
        hr, hc = (np.asarray(v, dtype=np.int64) for v in sp_h.get_triplet())
        # an upper triangle is mirrored: entry k of the full matrix is hess_nz[hsrc[k]]
        self._hsrc = np.arange(hr.size)
        if sp_h.is_triu():
            off = np.flatnonzero(hr != hc)
            hr, hc = np.concatenate([hr, hc[off]]), np.concatenate([hc, hr[off]])
            self._hsrc = np.concatenate([self._hsrc, off])
        stage = np.asarray(stage_of_variable, dtype=np.int64)
        # order the unknowns stage by stage: a constraint sits between the
        # first and last stage it touches; the start rows (one stage) before it
        lo = np.full(n_g, np.iinfo(np.int64).max)
        hi = np.full(n_g, -1)
        np.minimum.at(lo, jr, stage[jc])
        np.maximum.at(hi, jr, stage[jc])
        if np.any(hi < 0):
            raise ValueError("a constraint depends on no decision variable")
        last = int(stage.max())
        key_g = (lo + hi).astype(float)
        key_g[(lo == hi) & (lo == 0)] = -1.0  # the start rows come before x0
        key_g[(lo == hi) & (lo > 0) & (lo < last)] += 0.25  # a stage's own rows after it
        keys = np.concatenate([2.0 * stage - 0.5, key_g])
        order = np.argsort(keys, kind="stable")
        pos = np.empty_like(order)
        pos[order] = np.arange(order.size)
        self._order = order
        n = n_w + n_g
        rows = np.concatenate([hr, n_w + jr, jc])
        cols = np.concatenate([hc, jc, n_w + jr])
        pr, pc = pos[rows], pos[cols]
        self.kl = int(max(np.max(pr - pc), 0))
        self.ku = int(max(np.max(pc - pr), 0))
        if max(self.kl, self.ku) > MAX_BANDWIDTH:
            raise NotBandedError(max(self.kl, self.ku))
        self._n = n
        self._kkt_rows = rows  # unknown index of each KKT entry's row
        # LAPACK band storage (gbtrf), (2 kl + ku + 1, n) in Fortran order: entry
        # (i, j) at row kl + ku + i - j of column j; kept as its transpose
        self._band_rows = 2 * self.kl + self.ku + 1
        self._flat = pc * self._band_rows + (self.kl + self.ku + pr - pc)
        self._diag = pos * self._band_rows + (self.kl + self.ku)
        n_hraw = int(sp_h.nnz())
        # where each KKT entry's value comes from in [hess_nz, jac_nz]
        self._src = np.concatenate([self._hsrc, n_hraw + np.arange(jr.size),
                                    n_hraw + np.arange(jr.size)])  # fmt: skip

    @classmethod
    def try_build(
        cls,
        grad: ca.Function,
        jac_g: ca.Function,
        hess_l: ca.Function,
        stage_of_variable: np.ndarray,
        lbg: np.ndarray,
        ubg: np.ndarray,
        lbx: np.ndarray,
        ubx: np.ndarray,
    ) -> NewtonCorrector | None:
        """The corrector, or None where the KKT matrix is not banded enough
        (:class:`NotBandedError`); any other error propagates."""
        try:
            return cls(grad, jac_g, hess_l, stage_of_variable, lbg, ubg, lbx, ubx)
        except NotBandedError:
            return None

    def solve(
        self,
        w0: np.ndarray,
        lam_g0: np.ndarray,
        lam_x0: np.ndarray,
        params: np.ndarray,
        *,
        tol: float = 1e-8,
        max_iter: int = 30,
        max_active_set_changes: int = 4,
        active_tol: float = 1e-6,
        previous: tuple[np.ndarray, np.ndarray] | None = None,
        lbx: np.ndarray | None = None,
        ubx: np.ndarray | None = None,
    ) -> CorrectorResult:
        """Newton's method from ``(w0, lam_g0, lam_x0)`` with the active set they define.

        When the converged point violates a constraint left out of the
        active set, that constraint joins it; when an active multiplier has
        the wrong sign, its constraint leaves; Newton's method then goes on
        from there, up to ``max_active_set_changes`` times.

        Parameters
        ----------
        w0, lam_g0, lam_x0 : ndarray
            A previous solution and its multipliers (or a shifted guess).
        params : ndarray
            The NLP's parameter vector for the new problem (a new vehicle's
            numbers among them: the KKT system takes them as inputs).
        tol : float
            On the stationarity and constraint residuals (inf-norm).
        max_iter : int
            Newton steps in all before giving up.
        max_active_set_changes : int
            Corrections of the active set before giving up.
        active_tol : float
            A multiplier larger in magnitude marks its constraint active, if
            also (with ``previous``) the constraint's distance to its bound
            there is smaller than the multiplier (interior-point solvers
            leave small multipliers on constraints close to their bounds).
        previous : (w, g), optional
            The previous solution and its constraint values.
        lbx, ubx : ndarray, shape (n_w,), optional
            The variable bounds of this solve (a new vehicle's thrust bounds);
            by default those given at construction.
        """
        w, lam = self._w, self._lam
        w[:] = w0
        lam[:] = lam_g0
        self._p[:] = params
        lbg, ubg = self.lbg, self.ubg
        lbx = self.lbx if lbx is None else lbx
        ubx = self.ubx if ubx is None else ubx
        # the active set, as +1 (upper bound), -1 (lower bound) or 0 (inactive):
        # equalities, then the inequalities and bounds with a multiplier
        eq_g, eq_x = lbg == ubg, lbx == ubx
        side_g = _sides(lam_g0, active_tol)
        side_x = _sides(lam_x0, active_tol)
        if previous is not None:
            w_prev, g_prev = previous
            side_g[~_at_bound(side_g, lam_g0, g_prev, lbg, ubg)] = 0
            side_x[~_at_bound(side_x, lam_x0, w_prev, lbx, ubx)] = 0
        side_g[eq_g] = -1
        side_x[eq_x] = -1
        iterations = 0
        reason = ""
        lam_x = np.zeros(self.n_w)
        cost = np.zeros(1)
        for _ in range(max_active_set_changes + 1):
            converged, steps, reason = self._newton(
                side_g, side_x, tol, max_iter - iterations, (lbx, ubx)
            )
            iterations += steps
            cost, g, grad, _ = self._grad()
            lam_x = np.where(side_x != 0, -grad, 0.0)
            if not converged:
                break
            feas = 10 * tol
            # constraints and bounds to add (violated) and release (wrong sign)
            add_g_hi = (side_g == 0) & (g > ubg + feas)
            add_g_lo = (side_g == 0) & (g < lbg - feas)
            add_x_hi = (side_x == 0) & (w > ubx + feas)
            add_x_lo = (side_x == 0) & (w < lbx - feas)
            drop_g = ~eq_g & (side_g * lam < -feas)
            drop_x = ~eq_x & (side_x * lam_x < -feas)
            changes = [add_g_hi, add_g_lo, add_x_hi, add_x_lo, drop_g, drop_x]
            if not any(c.any() for c in changes):
                reason = ""
                break
            reason = (
                f"the active set changed ({int(sum(c.sum() for c in changes[:4]))} constraints "
                f"or bounds to add, {int(drop_g.sum() + drop_x.sum())} to release)"
            )
            side_g[add_g_hi], side_g[add_g_lo], side_g[drop_g] = 1, -1, 0
            side_x[add_x_hi], side_x[add_x_lo], side_x[drop_x] = 1, -1, 0
            lam[drop_g] = 0.0
        return CorrectorResult(
            success=not reason,
            w=w.copy(),
            lam_g=lam.copy(),
            lam_x=lam_x,
            cost=float(cost[0]),
            iterations=iterations,
            reason=reason,
        )

    def _newton(
        self,
        side_g: np.ndarray,
        side_x: np.ndarray,
        tol: float,
        max_iter: int,
        bounds: tuple[np.ndarray, np.ndarray],
    ) -> tuple[bool, int, str]:
        """Newton steps with a fixed active set: (converged, steps taken, why not)."""
        w, lam = self._w, self._lam
        n_w = self.n_w
        act_g, act_x = side_g != 0, side_x != 0
        b_g = np.where(side_g > 0, self.ubg, self.lbg)
        b_x = np.where(side_x > 0, bounds[1], bounds[0])
        lam[~act_g] = 0.0
        w[act_x] = b_x[act_x]
        # rows replaced by a trivial equation: an inactive constraint (its
        # multiplier stays 0) and an active bound (the variable is set to it)
        replaced = np.concatenate([act_x, ~act_g])
        keep = ~replaced[self._kkt_rows]
        dest, src = self._flat[keep], self._src[keep]
        diag_value = np.where(replaced, 1.0, 0.0)
        diag_value[n_w:][act_g] = -REGULARISATION
        set_diag = replaced.copy()
        set_diag[n_w:] = True
        diag_dest, diag_value = self._diag[set_diag], diag_value[set_diag]
        band_t = np.zeros((self._n, self._band_rows))  # the transpose of gbtrf's band
        rhs = np.zeros(self._n)
        factors: tuple[np.ndarray, np.ndarray] | None = None
        res_prev = res_first = np.inf
        steps = 0
        while True:
            _, g, grad, _ = self._grad()
            r_stat = np.where(act_x, 0.0, grad)
            r_g = np.where(act_g, g - b_g, 0.0)
            res = max(float(np.max(np.abs(r_stat), initial=0.0)),
                      float(np.max(np.abs(r_g), initial=0.0)))  # fmt: skip
            if not np.isfinite(res):
                return False, steps, "the Newton iterates left the domain (not finite)"
            if res <= tol:
                return True, steps, ""
            res_first = res if steps == 0 else res_first
            if res > DIVERGENCE * res_first:
                why = f"the Newton steps diverge (residual {res_first:.1e} -> {res:.1e})"
                return False, steps, why
            if steps >= max_iter:
                return False, steps, f"no convergence in the Newton steps (residual {res:.1e})"
            # a simplified step reuses the last factorisation while it contracts well
            if factors is None or res > CHORD_CONTRACTION * res_prev:
                # the Jacobian on a second thread while this one evaluates the
                # Hessian (CasADi releases the GIL while it evaluates)
                jac = _worker().submit(self._jac)
                hess_nz = self._hess()[-1]
                values = np.concatenate([hess_nz, jac.result()[1]])
                band_t.fill(0.0)
                np.put(band_t, dest, values.take(src))
                np.put(band_t, diag_dest, diag_value)
                lu, piv, info = _gbtrf(band_t.T, self.kl, self.ku, overwrite_ab=True)
                if info != 0:
                    return False, steps, f"singular KKT system (LAPACK gbtrf info {info})"
                factors = (lu, piv)
            rhs[:n_w] = -r_stat
            rhs[n_w:] = np.where(act_g, -r_g, -lam)
            step, _ = _gbtrs(factors[0], self.kl, self.ku, rhs[self._order], factors[1])
            d = np.empty(self._n)
            d[self._order] = step
            w += d[:n_w]
            lam += d[n_w:]
            steps += 1
            res_prev = res
