"""The simulated true vehicle: a model with its own numbers, and what a controller does not know.

A :class:`Plant` is the "real" side of a closed loop.  It is built from its
own vehicle (a :class:`~uv_casadi.model.VehicleParams`, a parameter file, or
the paper's vehicle) and model terms (``"full"`` by default), never from the
controller's model object, and adds:

* a current (:class:`~uv_casadi.closedloop.current.OceanCurrent`: constant,
  or a seeded random walk);
* per-thruster gain and offset, saturation and a first-order lag (the
  vehicle's own ``thrust_gain``, ``thrust_offset``, ``thrust_min``,
  ``thrust_max``, ``thruster_time_constant``, or overrides given here);
* a random disturbance: white generalised accelerations (turbulence, waves,
  tether or cable forces) of intensity ``disturbance`` (m/s^2/sqrt(Hz) =
  m/s/sqrt(s) in surge, sway, heave; rad/s/sqrt(s) in roll, pitch, yaw),
  drawn per plant step and held over it: after T seconds, without drag, a
  velocity would have wandered by ``disturbance sqrt(T)``;

simulated by RK4 on the quaternion model (no pitch singularity) at a step
``dt`` finer than the control period, in one call of compiled C per control
period (the step takes ``[thrust; disturbance]`` as its input and the current
through the model's numbers, so one library per structure serves every run).

Its state is never handed to a controller except through sensors
(:mod:`uv_casadi.closedloop.sensors`).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..caching import BoundedCache
from ..errors import CompilationError, CompilerWarning, InputError, NonFiniteStateError
from ..model.paramfile import load_params
from ..model.params import VehicleParams
from ..model.vehicle import VehicleModel, build_model
from ..simulation.integrators import RK4, ButcherTableau, explicit_step
from ..validation import check_instance, check_integer, check_number, check_state, check_vector
from .current import OceanCurrent
from .kernel import FunctionKernel, compile_disabled

__all__ = ["DEFAULT_DISTURBANCE", "Plant", "PlantSegment", "make_plant_step"]

DEFAULT_DISTURBANCE: tuple[float, ...] = (0.005, 0.005, 0.005, 0.002, 0.002, 0.002)
"""Intensity of the plant's random accelerations, [surge, sway, heave] in
m/s/sqrt(s) and [roll, pitch, yaw] in rad/s/sqrt(s): a calm sea at depth.
The estimator's default process noise
(:data:`~uv_casadi.closedloop.estimator.DEFAULT_PROCESS_NOISE`) is the same."""


def make_plant_step(model: VehicleModel, tableau: ButcherTableau = RK4) -> ca.Function:
    """The plant's step, ``plant_{method}_step(state, input, dt, numbers)``.

    Its outputs are ``(next_state, euler_state)``, as the rollouts' steps.

    ``input`` is ``[thrust (n_thrusters); a_d (6)]``: the commanded thrust
    and a generalised acceleration added to nu_dot, both held over the step;
    ``numbers`` is ``model.parametric.derive_numbers(p)`` (the current among
    them).  The next state is projected onto the unit quaternion.
    """
    par = model.parametric
    n_thr = model.n_thrusters
    n_states = model.n_states
    n_pose = 12 if model.kinematics == "euler" else 13
    x = ca.SX.sym("state", n_states)
    inp = ca.SX.sym("input", n_thr + 6)
    dt = ca.SX.sym("dt")
    numbers = par.derived.symbol
    kick = ca.vertcat(ca.SX.zeros(n_pose - 6), inp[n_thr:], ca.SX.zeros(n_states - n_pose))

    def rhs(state: Any) -> Any:
        return par.dynamics_numbers(state, inp[:n_thr], numbers) + kick

    x_next = par.project_state(explicit_step(rhs, x, dt, tableau))
    x_next, y_next = ca.cse([x_next, par.to_euler_state(x_next)])
    step = ca.Function(
        f"plant_{tableau.name}_step", [x, inp, dt, numbers], [x_next, y_next],
        ["state", "input", "dt", "numbers"], ["next_state", "euler_state"],
    )  # fmt: skip
    if step.has_free():
        raise RuntimeError("internal error: the plant step has free symbols")
    return step


_STEPS: BoundedCache[ca.Function] = BoundedCache(16)
_KERNELS: BoundedCache[Any] = BoundedCache(16)
_ACTUAL: BoundedCache[FunctionKernel] = BoundedCache(16)


@dataclass
class PlantSegment:
    """What the plant did over some steps.

    Attributes
    ----------
    euler_states : numpy.ndarray, shape (n + 1, 12)
        True 12-vectors [eta; nu] at the n + 1 grid times, the first the
        start of the segment.
    current : numpy.ndarray, shape (n + 1, 3)
        True current (NED, m/s) over each step; the last row is its value at
        the end.
    """

    euler_states: np.ndarray
    current: np.ndarray


class Plant:
    """The true vehicle of a closed loop (see the module docstring).

    Parameters
    ----------
    params : VehicleParams, path-like or None, optional
        The true vehicle: its numbers, or a TOML parameter file
        (``uv-casadi params``).  Default the paper's vehicle.
    terms : str or sequence of str, optional
        Its model terms (:func:`~uv_casadi.model.build_model`); default
        ``"full"``.  A current needs the ``current`` term.
    current : OceanCurrent, 3 floats or None, optional
        The water's velocity (NED, m/s): a constant 3-vector, or an
        :class:`OceanCurrent` (a random walk).  ``None`` (default): the
        vehicle's own ``params.current``, constant.
    thrust_gain, thrust_offset, thrust_min, thrust_max : float, sequence or None, optional
        Per-thruster gain (-), offset (N), saturation bounds (N), in place of
        the vehicle's own (``None``: keep them).
    time_constant : float or None, optional
        Thruster lag (s), in place of the vehicle's own.
    disturbance : 6 floats, optional
        Intensity of the random accelerations (see the module docstring);
        default :data:`DEFAULT_DISTURBANCE`; zeros for none.
    dt : float, optional
        Integration step (s); default 0.01.  A control period must be a whole
        number of steps.
    compiled : bool or None, optional
        Compiled C (``None``: unless ``UV_CASADI_NO_COMPILE`` is set; warns
        and interprets where no compiler works).

    Attributes
    ----------
    model_ : VehicleModel
        Set by :meth:`reset`, as the attributes below: the plant's own model
        (quaternion kinematics), built from :attr:`params_`.
    params_ : VehicleParams
        The true vehicle, overrides applied.
    ocean_current_ : OceanCurrent
    disturbance_ : numpy.ndarray, shape (6,)
    dt_ : float
    state_ : numpy.ndarray
        The model state now.
    time_ : float
        Time (s).
    current_ : numpy.ndarray, shape (3,)
        The current now (NED, m/s).

    Notes
    -----
    The constructor stores its arguments; :meth:`reset` validates them and
    builds the model.  Change an attribute (``plant.params = ...``) and call
    :meth:`reset` again for another vehicle: nothing is shared with a
    controller's model.
    """

    def __init__(
        self,
        params: VehicleParams | str | os.PathLike[str] | None = None,
        *,
        terms: Any = "full",
        current: OceanCurrent | Any = None,
        thrust_gain: Any = None,
        thrust_offset: Any = None,
        thrust_min: Any = None,
        thrust_max: Any = None,
        time_constant: float | None = None,
        disturbance: Any = DEFAULT_DISTURBANCE,
        dt: float = 0.01,
        compiled: bool | None = None,
    ) -> None:
        self.params = params
        self.terms = terms
        self.current = current
        self.thrust_gain = thrust_gain
        self.thrust_offset = thrust_offset
        self.thrust_min = thrust_min
        self.thrust_max = thrust_max
        self.time_constant = time_constant
        self.disturbance = disturbance
        self.dt = dt
        self.compiled = compiled

    def __repr__(self) -> str:
        return f"Plant(params={self.params!r}, terms={self.terms!r}, current={self.current!r})"

    # -- set up a run ---------------------------------------------------------------
    def vehicle(self) -> VehicleParams:
        """The true vehicle's parameters, overrides applied (validated)."""
        params = self.params
        if params is None:
            base = VehicleParams()
        elif isinstance(params, (str, os.PathLike)):
            base = load_params(params)
        else:
            check_instance("params", params, VehicleParams, "or a parameter file")
            base = params
        changes: dict[str, Any] = {}
        for name, field in (
            ("thrust_gain", "thrust_gain"), ("thrust_offset", "thrust_offset"),
            ("thrust_min", "thrust_min"), ("thrust_max", "thrust_max"),
            ("time_constant", "thruster_time_constant"),
        ):  # fmt: skip
            value = getattr(self, name)
            if value is not None:
                changes[field] = tuple(np.ravel(value).tolist()) if np.ndim(value) else value
        if not changes:
            return base
        try:
            return base.replace(**changes)
        except InputError as exc:  # name the Plant's argument, not the field
            field_of = {
                "VehicleParams.thrust_gain": "thrust_gain",
                "VehicleParams.thrust_offset": "thrust_offset",
                "VehicleParams.thrust_min": "thrust_min",
                "VehicleParams.thrust_max": "thrust_max",
                "VehicleParams.thruster_time_constant": "time_constant",
            }
            raise InputError(field_of.get(exc.argument, exc.argument), exc.detail) from None

    def ocean_current(self) -> OceanCurrent:
        """The plant's current as an :class:`OceanCurrent` (validated)."""
        cur = self.current
        if cur is None:
            return OceanCurrent(self.vehicle().current)
        if isinstance(cur, OceanCurrent):
            return cur
        vec = check_vector("current", cur, 3, unit="m/s", what="[north, east, down]")
        return OceanCurrent((float(vec[0]), float(vec[1]), float(vec[2])))

    def reset(self, x0: Any = None, seed: Any = None) -> Plant:
        """Validate, build the plant's model and start it at ``x0``.

        Parameters
        ----------
        x0 : array (12,), optional
            True initial [eta; nu] (m, rad, m/s, rad/s); default at rest at the
            origin, level.  Thruster-lag states start at the thrusts that
            hold nothing (zero).
        seed : int, SeedSequence or None, optional
            Seeds the current's walk and the disturbance (two independent
            streams).

        Returns
        -------
        Plant
            ``self``, with :attr:`model_`, :attr:`state_`, :attr:`time_`,
            :attr:`current_` set.
        """
        params = self.vehicle()
        model = build_model(params, terms=self.terms, kinematics="quaternion")
        current = self.ocean_current()
        if "current" not in model.terms and (
            not current.is_constant or any(v != 0.0 for v in current.velocity)
        ):
            raise InputError(
                "current", f"needs a plant model with the 'current' term; {model.name} has none"
            )
        dist = check_vector(
            "disturbance", self.disturbance, 6, unit="m/s/sqrt(s), rad/s/sqrt(s)",
            what="[surge, sway, heave, roll, pitch, yaw]", non_negative=True,
        )  # fmt: skip
        dt = check_number("dt", self.dt, unit="s", positive=True)
        state0 = check_state("x0", x0)
        rng_current, rng_dist = (np.random.default_rng(s) for s in _seed_sequence(seed).spawn(2))
        self.model_ = model
        self.params_ = params
        self.ocean_current_ = current
        self.disturbance_ = dist
        self.dt_ = dt
        self.state_ = model.model_state(state0)
        self.time_ = 0.0
        self.current_ = np.array(current.velocity, dtype=float)
        self._rng_current = rng_current
        self._rng_disturbance = rng_dist
        self._numbers = np.array(model.numbers, dtype=float)
        self._current_at = model.parametric.derived.slice_of("current").start
        self._runner = _runner(model, self.compiled)
        # the parametric Function (p an input): one library per structure, not per plant
        self._p = np.array(model.p, dtype=float)
        self._actual = _ACTUAL.get(
            (model.structure, self.compiled),
            lambda: FunctionKernel(model.parametric.actual_thrust, self.compiled),
        )
        self._disturbed = bool(np.any(dist > 0))
        self._kick_scale = dist / np.sqrt(dt)  # the kicks' standard deviations per step
        return self

    @property
    def truth(self) -> np.ndarray:
        """The true 12-vector [eta; nu] now."""
        return self.model_.euler_state(self.state_)

    def actual_thrust(self, thrust: Any) -> np.ndarray:
        """The thrust acting on the hull now for a commanded ``thrust`` (after gain, offset,
        saturation; from the lag states with a lag), shape (n_thrusters,)."""
        out = self._actual(self.state_, np.asarray(thrust, dtype=float), self._p)[0]
        return np.array(out, dtype=float).reshape(-1)

    def advance(self, thrust: Any, n_steps: int) -> PlantSegment:
        """Run ``n_steps`` steps of :attr:`dt_` under a commanded ``thrust`` held over them.

        Parameters
        ----------
        thrust : array (n_thrusters,)
            Commanded thrust (N); the plant applies its own gain, offset,
            saturation and lag.
        n_steps : int

        Returns
        -------
        PlantSegment

        Raises
        ------
        NonFiniteStateError
            When the state goes NaN or infinite.
        """
        f = check_vector("thrust", thrust, self.model_.n_thrusters, unit="N")
        n = check_integer("n_steps", n_steps, minimum=1)
        return self._advance(f, n)

    def _advance(self, f: np.ndarray, n: int) -> PlantSegment:
        """:meth:`advance` of a thrust and a step count already checked (the closed loop's:
        finite, of the thrusters' count; at least one step)."""
        n_thr = f.size
        dt = self.dt_
        current = self.ocean_current_.profile(n, dt, self._rng_current, start=self.current_)
        inputs = np.empty((n, n_thr + 6))
        inputs[:, :n_thr] = f
        if self._disturbed:
            inputs[:, n_thr:] = self._rng_disturbance.standard_normal((n, 6)) * self._kick_scale
        else:
            inputs[:, n_thr:] = 0.0
        states, euler, done = self._runner(self.state_, inputs, dt, self._numbers, current[:n])
        if done < n:
            raise NonFiniteStateError(
                f"the plant's state became non-finite at t = {self.time_ + (done + 1) * dt:.4g} s",
                time=self.time_ + (done + 1) * dt,
                step=done + 1,
            )
        self.state_ = states[-1].copy()
        self.time_ += n * dt
        self.current_ = current[-1].copy()
        return PlantSegment(euler_states=euler, current=current)


def _seed_sequence(seed: Any) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is not None:
        check_integer("seed", seed, minimum=0)
    return np.random.SeedSequence(seed)


class _Interpreted:
    """The plant step's ``mapaccum``, where no compiler works (the compiled rollout's call)."""

    def __init__(self, step: ca.Function, to_euler: ca.Function, current_at: int) -> None:
        self.step = step
        self.to_euler = to_euler
        self.current_at = current_at
        self._maps: dict[int, ca.Function] = {}

    def __call__(
        self, state0: np.ndarray, inputs: np.ndarray, dt: float, numbers: np.ndarray,
        current: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, int]:  # fmt: skip
        n = inputs.shape[0]
        fn = self._maps.get(n)
        if fn is None:
            fn = self._maps[n] = self.step.mapaccum(f"{self.step.name()}_x{n}", n)
        per_step = np.tile(numbers[:, None], (1, n))
        per_step[self.current_at : self.current_at + 3, :] = current.T
        xs, ys = fn(state0, inputs.T, np.full((1, n), dt), per_step)
        first = np.asarray(self.to_euler(state0), dtype=float).reshape(1, -1)
        states = np.vstack([state0[None, :], np.asarray(xs).T])
        euler = np.vstack([first, np.asarray(ys).T])
        bad = ~np.all(np.isfinite(states), axis=1)
        done = int(np.argmax(bad)) - 1 if bad.any() else n
        return states, euler, done


def _runner(model: VehicleModel, compiled: bool | None) -> Any:
    """The compiled rollout of the plant step, or its interpreted ``mapaccum``."""
    step = _STEPS.get(model.structure, lambda: make_plant_step(model))
    current_at = model.parametric.derived.slice_of("current").start
    want = (not compile_disabled()) if compiled is None else bool(compiled)
    if want:
        from ..simulation.compiled import cache_dir, compile_rollout

        try:
            return _KERNELS.get(
                (model.structure, str(cache_dir())),
                lambda: compile_rollout(step, model.to_euler_state, current_at),
            )
        except CompilationError as exc:
            warnings.warn(
                f"no C compiler could build the plant ({exc}); using the interpreted CasADi step",
                CompilerWarning,
                stacklevel=3,
            )
    return _Interpreted(step, model.to_euler_state, current_at)
