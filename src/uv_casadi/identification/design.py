"""Experiment design: a manoeuvre that makes chosen numbers identifiable (D-optimal).

The hull is unstable in open loop (the Munk moment), so a designed
experiment is flown **in closed loop**: the LQR autopilot
(:func:`~uv_casadi.analysis.autopilot.design_autopilot`) tracks a designed
sequence of heading and depth commands, one pair per segment, at a cruise
speed; the thrust it commands (clipped to the thrust bounds) is recorded and
is what :func:`~uv_casadi.identification.identify` replays.  The design
maximises the log-determinant of the Gauss-Newton information of the scaled
numbers (every state measured at the stated noise, the initial state
estimated), computed by the identification's own multiple-shooting
sensitivities (exact Jacobians) on the model's prediction of the run, over
the commands by a derivative-free search (Powell) within the depth and
heading bounds.  The baseline is the paper's constant-thrust cases, scaled
into the same thrust bounds, flown open loop for the same duration (cut
where the pitch passes 80 deg, where the Euler-angle channels end).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..caching import BoundedCache
from ..errors import InputError
from ..model.vehicle import VehicleModel
from ..validation import check_instance, check_integer, check_number
from .experiment import CHANNELS, DEFAULT_NOISE, Experiment
from .fit import expected_information

__all__ = ["ExperimentDesign", "baseline_information", "design_experiment"]

_PLAIN: BoundedCache[Any] = BoundedCache(8)


@dataclass
class ExperimentDesign:
    """What :func:`design_experiment` returns.

    Attributes
    ----------
    names : list of str
    headings, depths, blend : numpy.ndarray (segments,)
        The commands per segment (rad, m) and the weight of the fast autopilot.
    speeds : (float, float)
        Cruise speeds of the slow and the fast autopilot (m/s).
    experiment : Experiment
        The model's prediction of the designed run (noise-free states as the
        measurements, the noise stated): its ``thrust`` is the commanded history.
    law : callable
        ``thrust(t, state)``: the autopilot with the designed commands, to fly it
        (on a :class:`~uv_casadi.closedloop.Plant` with
        :func:`~uv_casadi.identification.record_experiment`).
    standard_errors : numpy.ndarray
        Expected standard errors (SI) of the numbers from the designed run.
    baseline_errors : dict of str to numpy.ndarray
        The same for each of the paper's constant-thrust cases (inf where a number
        is not identifiable from that case).
    log_det : float
        Log-determinant of the scaled information of the design.
    evaluations : int
    """

    names: list[str]
    headings: np.ndarray
    depths: np.ndarray
    blend: np.ndarray
    speeds: tuple[float, float]
    experiment: Experiment
    law: Any
    standard_errors: np.ndarray
    baseline_errors: dict[str, np.ndarray]
    log_det: float
    evaluations: int
    experiment_guess: np.ndarray | None = None

    def best_baseline(self) -> np.ndarray:
        """The smallest baseline standard error of each number over the paper's cases."""
        return np.min(np.stack(list(self.baseline_errors.values())), axis=0)

    def improvement(self) -> np.ndarray:
        """Best baseline standard error over the designed one, per number."""
        return self.best_baseline() / self.standard_errors

    def plot(self, path: Any = None) -> Any:
        """Expected standard errors (relative to the first guess) of the design and of each
        paper case, per number, on a log scale; written to ``path`` when given."""
        from ..plotting import _new_figure

        fig = _new_figure((7.0, 3.2))
        ax = fig.add_subplot()
        rows = {"designed": self.standard_errors, **self.baseline_errors}
        p0 = np.abs(self.experiment_guess) if self.experiment_guess is not None else 1.0
        width = 0.8 / len(rows)
        x = np.arange(len(self.names))
        for k, (label, se) in enumerate(rows.items()):
            rel = np.where(np.isfinite(se), se / p0, np.nan)
            ax.bar(x + (k - (len(rows) - 1) / 2) * width, rel, width, label=label)
        ax.set_yscale("log")
        ax.set_xticks(x, [n.split(".")[-1] for n in self.names], fontsize=8)
        ax.set_ylabel("standard error / first guess")
        ax.set_title("expected standard errors: designed manoeuvre against the paper's cases",
                     fontsize=9)  # fmt: skip
        ax.legend(fontsize=7)
        if path is not None:
            from pathlib import Path

            from ..files import atomic_path
            from ..plotting import _png_bytes

            with atomic_path(path, suffix=".png") as tmp:
                Path(tmp).write_bytes(_png_bytes(fig, 110))  # drawn once
        return fig

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""

        def fin(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "names": self.names,
            "speeds": list(self.speeds),
            "blend": self.blend.tolist(),
            "headings_deg": np.degrees(self.headings).tolist(),
            "depths": self.depths.tolist(),
            "standard_errors": [fin(v) for v in self.standard_errors],
            "baseline_errors": {k: [fin(x) for x in v] for k, v in self.baseline_errors.items()},
            "log_det": self.log_det,
        }


class _Commands:
    """Two autopilots (slow and fast cruise) blended per segment, with its heading and depth."""

    def __init__(
        self, autopilots: Sequence[Any], headings: np.ndarray, depths: np.ndarray,
        blend: np.ndarray, seg: float,
    ) -> None:  # fmt: skip
        self.autopilots = autopilots
        self.headings = headings
        self.depths = depths
        self.blend = blend
        self.seg = seg

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        k = min(int(t / self.seg + 1e-9), self.headings.size - 1)
        out = []
        for ap in self.autopilots:
            ap.heading = float(self.headings[k])
            ap.depth = float(self.depths[k])
            out.append(np.asarray(ap(t, state), dtype=float))
        a = float(self.blend[k])
        return (1 - a) * out[0] + a * out[-1]


def _predict(
    model: VehicleModel, law: Any, duration: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """States (N + 1, 12) and commanded thrust (N, n) of the model under a law held per sample.

    RK4 steps of ``dt`` on the Euler model (compiled where a compiler works), the law
    evaluated at each sample; the run stops early where |pitch| passes 80 deg.
    """
    from ..closedloop.kernel import FunctionKernel
    from ..simulation.integrators import numbers_step

    euler = model.with_kinematics("euler")
    step = _PLAIN.get(euler.structure, lambda: FunctionKernel(numbers_step(euler, "rk4")))
    numbers = np.asarray(euler.numbers, dtype=float)
    n = round(duration / dt)
    states = np.zeros((n + 1, 12))
    thrust = np.zeros((n, euler.n_thrusters))
    for k in range(n):
        thrust[k] = law(k * dt, states[k])
        states[k + 1] = step(states[k], thrust[k], dt, numbers)[0]
        if not np.all(np.isfinite(states[k + 1])) or abs(states[k + 1, 4]) > math.radians(80.0):
            return states[: k + 1], thrust[:k]
    return states, thrust


def _run_experiment(
    states: np.ndarray, thrust: np.ndarray, dt: float, noise: Mapping[str, float]
) -> Experiment:
    n = thrust.shape[0]
    meas = {c: states[: n + 1, CHANNELS.index(c)] for c in noise}
    return Experiment(
        time=np.arange(n + 1) * dt, thrust=thrust, measurements=meas, noise=dict(noise),
        x0=states[0],
    )  # fmt: skip


def _errors(info: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Standard errors (SI); inf for a number in a direction the information does not see."""
    lam, vec = np.linalg.eigh(0.5 * (info + info.T))
    bad = lam <= 1e-9 * max(float(lam.max()), 1e-300)
    out = np.full(info.shape[0], np.inf)
    good = ~bad
    cov = (vec[:, good] / lam[good]) @ vec[:, good].T
    se = np.sqrt(np.clip(np.diag(cov), 0, None)) * scale
    touched = (
        (np.abs(vec[:, bad]) > 1e-6).any(axis=1) if bad.any() else np.zeros(info.shape[0], bool)
    )
    out[~touched] = se[~touched]
    return out


def _within_depth(states: np.ndarray, n: int, depth_bounds: tuple[float, float]) -> int:
    """Samples of a run before its pitch passes 80 deg or its depth leaves the bounds.

    The same cut for the design and the baseline: what is recorded past a bound does
    not count (at least one step is kept).
    """
    bad = np.nonzero(
        (np.abs(states[:, 4]) > math.radians(80.0))
        | (states[:, 2] < depth_bounds[0])
        | (states[:, 2] > depth_bounds[1])
    )[0]
    return n if not bad.size else min(n, max(int(bad[0]) - 1, 1))


def baseline_information(
    model: VehicleModel,
    estimate: Sequence[str],
    duration: float,
    *,
    thrust_max: float,
    depth_bounds: tuple[float, float] = (-np.inf, np.inf),
    sample_rate: float = 10.0,
    noise: Mapping[str, float] | None = None,
) -> dict[str, np.ndarray]:
    """Expected standard errors (SI) from each of the paper's constant-thrust cases.

    Each case is scaled down into ``thrust_max`` (when it exceeds it) and flown open
    loop for ``duration``, cut where |pitch| passes 80 deg or the depth leaves
    ``depth_bounds``: the same bounds as the design's.
    """
    from ..simulation.runner import PAPER_CASES

    noise = dict(DEFAULT_NOISE if noise is None else noise)
    dt = 1.0 / sample_rate
    euler = model.with_kinematics("euler")
    out: dict[str, np.ndarray] = {}
    for case, thrust in PAPER_CASES.items():
        f = np.array(thrust, dtype=float)
        f *= min(1.0, thrust_max / f.max())
        states, commanded = _predict(euler, lambda t, x, f=f: f, duration, dt)
        n = _within_depth(states, commanded.shape[0], depth_bounds)
        run = _run_experiment(states[: n + 1], commanded[:n], dt, noise)
        info, scale = expected_information(model, [run], estimate)
        out[case] = _errors(info, scale)
    return out


def design_experiment(
    model: VehicleModel,
    estimate: Sequence[str],
    duration: float,
    *,
    segments: int = 4,
    speeds: tuple[float, float] = (0.5, 1.5),
    thrust_max: float = 20.0,
    depth_bounds: tuple[float, float] = (-3.0, 3.0),
    max_heading: float = math.radians(60.0),
    sample_rate: float = 10.0,
    noise: Mapping[str, float] | None = None,
    max_evaluations: int = 200,
    criterion: str = "D",
    seed: int = 0,
    autopilot_weights: Mapping[str, float] | None = None,
) -> ExperimentDesign:
    """A closed-loop manoeuvre of ``duration`` that makes ``estimate`` as identifiable as possible.

    Parameters
    ----------
    model : VehicleModel
        The first guess of the vehicle (its ``full`` model): the design is for it.
    estimate : sequence of str
        The numbers to identify (as :func:`~uv_casadi.identification.identify`).
    duration : float
        Seconds.
    segments : int, optional
        Heading and depth commands, each held over ``duration / segments``.
    speeds : (float, float), optional
        Cruise speeds (m/s) of two autopilots whose laws each segment blends (a designed
        weight in [0, 1]): the speed changes that the surge numbers need.
    thrust_max : float, optional
        Thrust bound of every thruster (N), |f| <= thrust_max: the autopilot clips to it,
        and the baseline cases are scaled into it.
    depth_bounds : (float, float), optional
        Depth commands (m, down positive, from the start) lie within them.
    max_heading : float, optional
        Heading commands within +-this (rad).
    sample_rate : float, optional
        The experiment's grid (Hz).
    noise : mapping, optional
        Noise per measured channel; default :data:`DEFAULT_NOISE` on all twelve.
    max_evaluations : int, optional
        Of the information, in the search.
    criterion : {"D", "dominate"}, optional
        ``"D"`` (default): maximise the log-determinant of the scaled information
        (D-optimal).  ``"dominate"``: maximise the smallest ratio, over the numbers, of
        the best baseline's standard error to the design's (every number better than
        with any of the paper's cases).
    seed : int, optional
        Seeds the search's first point.
    autopilot_weights : mapping of str to float, optional
        Bryson's acceptable excursions of the two autopilots, over
        :data:`~uv_casadi.analysis.autopilot.DEFAULT_WEIGHTS` (those not given keep
        their default; :func:`~uv_casadi.analysis.autopilot.design_autopilot`).  Looser attitude
        weights (``{"theta": 1.0, "q": 2.0, "psi": 1.0, "r": 2.0}``) let the vehicle
        pitch and turn at once, which the yaw added mass needs: it enters the roll and
        pitch equations through the added-mass Coriolis terms in ``q r`` and ``p r``.

    Returns
    -------
    ExperimentDesign
    """
    from scipy.optimize import minimize

    from ..analysis.autopilot import design_autopilot

    check_instance("model", model, VehicleModel, "from build_model()")
    duration = check_number("duration", duration, unit="s", positive=True)
    segments = check_integer("segments", segments, minimum=1, maximum=20)
    slow, fast = (check_number("speeds", v, unit="m/s", positive=True) for v in speeds)
    thrust_max = check_number("thrust_max", thrust_max, unit="N", positive=True)
    lo_z, hi_z = (float(v) for v in depth_bounds)
    if not lo_z < hi_z:
        raise InputError(
            "depth_bounds", f"must be (lower, upper) with lower < upper, got {depth_bounds}"
        )
    noise = dict(DEFAULT_NOISE if noise is None else noise)
    dt = 1.0 / float(sample_rate)
    quat = model.with_kinematics("quaternion")
    from ..analysis.autopilot import DEFAULT_WEIGHTS

    weights = {**DEFAULT_WEIGHTS, **dict(autopilot_weights or {})}
    autopilots = [
        design_autopilot(quat, v, weights=weights, thrust_limits=(-thrust_max, thrust_max))
        for v in (slow, fast)
    ]
    seg = duration / segments
    count = [0]

    def decode(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = max_heading * np.tanh(v[:segments])
        z = lo_z + (hi_z - lo_z) * 0.5 * (1 + np.tanh(v[segments : 2 * segments]))
        a = 0.5 * (1 + np.tanh(v[2 * segments :]))
        return h, z, a

    def predict(v: np.ndarray) -> tuple[Experiment, Any]:
        h, z, a = decode(v)
        law = _Commands(autopilots, h, z, a, seg)
        states, thrust = _predict(quat, law, duration, dt)
        return _run_experiment(states, thrust, dt, noise), law

    from ..validation import check_choice

    check_choice("criterion", criterion, ("D", "dominate"))
    base = baseline_information(
        model, estimate, duration, thrust_max=thrust_max, depth_bounds=(lo_z, hi_z),
        sample_rate=sample_rate, noise=noise,
    )  # fmt: skip
    best = np.min(np.stack(list(base.values())), axis=0)

    def objective(v: np.ndarray) -> float:
        count[0] += 1
        try:
            run, _ = predict(v)
            info, scale = expected_information(model, [run], estimate)
            sign, logdet = np.linalg.slogdet(info)
        except Exception:  # a command the vehicle cannot fly: the search moves on
            return 1e6
        if sign <= 0:
            return 1e6
        # the depth commands lie within the bounds; an overshoot past them is penalised
        # (1 per 0.1 m), so that the flown run stays within the baseline's bounds
        z = run.measurements["z"]
        over = 10.0 * max(float(np.max(z - hi_z)), float(np.max(lo_z - z)), 0.0)
        if criterion == "D":
            return -float(logdet) + over
        se = _errors(info, scale)
        return -float(np.min(np.where(np.isfinite(best), best / se, 1e3))) + over

    rng = np.random.default_rng(seed)
    v0 = np.concatenate([
        np.arctanh(np.clip(0.8 * np.where(np.arange(segments) % 2 == 0, 1.0, -1.0), -0.99, 0.99))
        + 0.1 * rng.standard_normal(segments),
        np.zeros(segments) + 0.1 * rng.standard_normal(segments),
        np.where(np.arange(segments) % 2 == 0, 1.5, -1.5) + 0.1 * rng.standard_normal(segments),
    ])  # fmt: skip
    res = minimize(
        objective, v0, method="Powell", options={"maxfev": max_evaluations, "xtol": 1e-2}
    )
    run, law = predict(res.x)
    info, scale = expected_information(model, [run], estimate)
    names = run_names(model, estimate)
    h, z, a = decode(res.x)
    return ExperimentDesign(
        names=names, headings=h, depths=z, blend=a, speeds=(slow, fast), experiment=run, law=law,
        standard_errors=_errors(info, scale), baseline_errors=base,
        log_det=float(np.linalg.slogdet(info)[1]), evaluations=count[0],
        experiment_guess=np.array(
            [model.p[i] for i in model.parametric.layout.indices(names)], dtype=float
        ),
    )  # fmt: skip


def run_names(model: VehicleModel, estimate: Sequence[str]) -> list[str]:
    """The entry names ``estimate`` resolves to."""
    from .fit import estimate_names

    return estimate_names(model.with_kinematics("euler"), estimate)[0]
