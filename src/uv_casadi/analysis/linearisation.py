"""Exact linearisation and linear analysis with python-control.

:func:`linearize` differentiates the model's CasADi right-hand side (exact
Jacobians, no finite differences) and returns a named
:class:`control.StateSpace`.  The linear model is always the 12-state Euler
form [eta; nu] (plus the actual thrusts when a thruster lag is on): a
quaternion model is reduced by linearising the Euler-angle twin of the same
model (same parameters and terms), whose state is a minimal coordinate
chart of the same dynamics away from theta = +-90 deg.

The analysis functions name what they find in words: the motions (surge,
sway, heave, roll, pitch, yaw) whose states a mode, an uncontrollable or an
unobservable subspace lives in.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..errors import InputError
from ..model.kinematics import EULER_COS_THETA_MIN
from ..model.vehicle import VehicleModel
from ..validation import check_instance, check_vector

__all__ = [
    "MOTIONS",
    "Mode",
    "SubspaceReport",
    "controllability",
    "euler_twin",
    "linearize",
    "modes",
    "observability",
    "oscillation",
]

MOTIONS: dict[str, str] = {
    "x": "surge", "u": "surge", "y": "sway", "v": "sway", "z": "heave", "w": "heave",
    "phi": "roll", "p": "roll", "theta": "pitch", "q": "pitch", "psi": "yaw", "r": "yaw",
}  # fmt: skip
"""The motion each state belongs to."""

RANK_TOL = 1e-9


def euler_twin(model: VehicleModel) -> VehicleModel:
    """Deprecated: use ``model.with_kinematics("euler")``."""
    warnings.warn(
        'euler_twin(model) is deprecated; use model.with_kinematics("euler")',
        DeprecationWarning,
        stacklevel=2,
    )
    return model.with_kinematics("euler")


def linearize(
    model: VehicleModel,
    state: Any = None,
    thrust: Any = None,
    *,
    name: str | None = None,
) -> control.StateSpace:
    """Exact linearisation x_dot = A x + B f at an operating point.

    Parameters
    ----------
    model : VehicleModel
        Euler or quaternion (reduced to its Euler twin, see the module).
    state : array (12,) or (n_states,), optional
        The operating point [eta; nu] (m, rad, m/s, rad/s), plus the actual
        thrusts when a lag is on (default: equal to ``thrust``).  Default:
        at rest at the origin.
    thrust : array (n_thrusters,), optional
        Thrust (N) at the operating point; default zero.
    name : str, optional
        Name of the system.

    Returns
    -------
    control.StateSpace
        States x..r (and f1_actual.. with a lag), inputs f1..f4, outputs
        equal to the states (C = I, D = 0).

    Raises
    ------
    InputError
        On an operating point of the wrong size or with non-finite values,
        or at the Euler singularity |theta| = 90 deg.
    """
    check_instance("model", model, VehicleModel, "from build_model()")
    lin = model.with_kinematics("euler")
    n, m = lin.n_states, lin.n_thrusters
    f0 = np.zeros(m) if thrust is None else check_vector("thrust", thrust, m, unit="N")
    x0 = np.zeros(n)
    if state is not None:
        s = check_vector("state", state, sorted({12, n}), what="[eta; nu] (+ actual thrusts)")
        x0[: s.size] = s
        if s.size == 12 and n > 12:
            x0[12:] = f0  # actual thrusts at their steady value
    elif n > 12:
        x0[12:] = f0
    if abs(math.cos(x0[4])) < EULER_COS_THETA_MIN:
        raise InputError(
            "state",
            "has theta at the Euler-angle singularity (+-90 deg, |cos theta| < "
            f"{EULER_COS_THETA_MIN:g}): no linear model there",
        )
    a, b = (np.asarray(v) for v in lin.jacobians(x0, f0))
    names = list(lin.state_names)
    return control.ss(
        a, b, np.eye(n), np.zeros((n, m)),
        states=names, inputs=[f"f{i + 1}" for i in range(m)], outputs=names,
        name=name or f"{lin.name} linearised",
    )  # fmt: skip


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of A and what moves in it."""

    eigenvalue: complex
    natural_frequency: float  # rad/s, |lambda|
    damping_ratio: float  # -Re(lambda) / |lambda| (1 for lambda = 0 by convention: nan)
    motions: tuple[str, ...]  # dominant motions, largest first

    @property
    def stable(self) -> bool:
        return self.eigenvalue.real < 0


def _state_names(sys: control.StateSpace) -> list[str]:
    return [str(s) for s in sys.state_labels]


def _motions_of(weights: np.ndarray, names: Sequence[str], share: float = 0.2) -> tuple[str, ...]:
    """Motions holding at least ``share`` of the weight, largest first."""
    total: dict[str, float] = {}
    for wgt, name in zip(weights, names, strict=True):
        key = MOTIONS.get(name, name)
        total[key] = total.get(key, 0.0) + float(wgt)
    s = sum(total.values()) or 1.0
    ranked = sorted(total.items(), key=lambda kv: -kv[1])
    return tuple(k for k, v in ranked if v / s >= share)


def modes(sys: control.StateSpace) -> list[Mode]:
    """Eigenvalues of A with natural frequency, damping ratio and the motions involved."""
    a = np.asarray(sys.A)
    vals, vecs = np.linalg.eig(a)
    names = _state_names(sys)
    out = []
    for lam, vec in zip(vals, vecs.T, strict=True):
        mag = abs(lam)
        zeta = -lam.real / mag if mag > 1e-12 else math.nan
        out.append(
            Mode(complex(lam), float(mag), float(zeta), _motions_of(np.abs(vec) ** 2, names))
        )
    out.sort(key=lambda md: (md.eigenvalue.real, md.eigenvalue.imag))
    return out


def oscillation(sys: control.StateSpace, motion: str) -> tuple[float, float]:
    """(natural frequency rad/s, damping ratio) of the oscillatory mode of a motion.

    Raises
    ------
    InputError
        When no complex mode is dominated by that motion.
    """
    best = None
    for md in modes(sys):
        if md.eigenvalue.imag > 1e-9 and md.motions and md.motions[0] == motion:
            best = md
    if best is None:
        raise InputError("motion", f"= {motion!r}: no oscillatory mode of it in this linear model")
    return best.natural_frequency, best.damping_ratio


@dataclass(frozen=True)
class SubspaceReport:
    """Rank of a controllability or observability test and what it leaves out."""

    rank: int
    n_states: int
    missing_states: tuple[str, ...]  # states mostly outside the subspace
    missing_motions: tuple[str, ...]  # their motions, in words

    @property
    def full(self) -> bool:
        return self.rank == self.n_states


def _krylov_basis(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Orthonormal basis of span[B, AB, A^2 B, ...] (the controllable subspace)."""
    n = a.shape[0]
    scale = max(1.0, float(np.linalg.norm(a)), float(np.linalg.norm(b)))

    def orth(m: np.ndarray) -> np.ndarray:
        if m.size == 0:
            return np.zeros((n, 0))
        u, s, _ = np.linalg.svd(m, full_matrices=False)
        return u[:, s > RANK_TOL * scale * max(1.0, s.max() if s.size else 1.0)]

    basis = orth(b)
    for _ in range(n):
        grown = orth(np.hstack([basis, a @ basis]))
        if grown.shape[1] == basis.shape[1]:
            break
        basis = grown
    return basis


def _report(basis: np.ndarray, names: Sequence[str]) -> SubspaceReport:
    n = len(names)
    proj = basis @ basis.T if basis.size else np.zeros((n, n))
    outside = 1.0 - np.clip(np.diag(proj), 0.0, 1.0)
    missing = tuple(nm for nm, o in zip(names, outside, strict=True) if o > 0.5)
    motions = tuple(dict.fromkeys(MOTIONS.get(nm, nm) for nm in missing))
    return SubspaceReport(int(basis.shape[1]), n, missing, motions)


def controllability(sys: control.StateSpace) -> SubspaceReport:
    """Rank of the controllability matrix [B, AB, ...] and the uncontrollable states.

    The rank comes from an orthonormal Krylov (staircase) basis rather than
    the raw Kalman matrix, whose columns span many orders of magnitude.
    """
    return _report(_krylov_basis(np.asarray(sys.A), np.asarray(sys.B)), _state_names(sys))


def observability(sys: control.StateSpace, sensors: Sequence[str]) -> SubspaceReport:
    """Observability from measuring some states (e.g. depth z, attitude, body velocities).

    Parameters
    ----------
    sys : control.StateSpace
        From :func:`linearize`.
    sensors : sequence of str
        State names measured, e.g. ``["z", "phi", "theta", "psi", "u", "v", "w"]``.
    """
    names = _state_names(sys)
    unknown = [s for s in sensors if s not in names]
    if unknown or not sensors:
        raise InputError(
            "sensors", f"must be state names ({', '.join(names)}), got {list(sensors)}"
        )
    c = np.zeros((len(sensors), len(names)))
    for i, s in enumerate(sensors):
        c[i, names.index(s)] = 1.0
    # observable subspace = controllable subspace of the dual (A^T, C^T)
    return _report(_krylov_basis(np.asarray(sys.A).T, c.T), names)
