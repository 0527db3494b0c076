"""Many cases in one call: :func:`simulate_batch` -> :class:`BatchResult`.

Every case of a batch shares the model's structure (terms, kinematics,
thruster count, lag, saturation, CG at the origin or not, strip points) and
may differ in everything else: its vehicle's numbers (``params``: a list of
:class:`~uv_casadi.model.VehicleParams` or rows of parameter vectors ``p``),
its initial state and its thrust.  One compiled rollout runs them all, on
every core: each thread runs chunks of cases, each chunk one call into C
(``uv_rollout_batch``, with Python's lock released) that runs them side by side
in vectors, four at a time with AVX2, each to its own bits
(:func:`~uv_casadi.simulation.compiled.simd_step`), and writes the cases' Euler
states, angles wrapped, straight into the batch's array.  A case that
fails (a non-finite state, the Euler singularity) is marked with its time and
reason; the others go on.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..model.kinematics import EULER_COS_THETA_MIN
from ..model.params import VehicleParams
from ..model.vehicle import EULER_STATE_NAMES, VehicleModel
from ..validation import check_instance, check_integer, check_memory, check_number, check_vector
from .integrators import ButcherTableau, make_rollout
from .results import Trajectory, thrust_names, wrap_angle
from .runner import PITCH_CLEAR, singular_row, steps_for

__all__ = ["BatchResult", "check_parameter_rows", "simulate_batch"]

STATUS_OK = "ok"
STATUS_NONFINITE = "nonfinite"
STATUS_SINGULAR = "euler_singularity"

CHUNK_STEPS = 1 << 20
"""At most about this many case-steps in one call into C (about a second of the ``full``
model): Python gets its turn between chunks, so an interrupt is seen within one."""

LANES = 4
"""Cases the compiled loop runs side by side (four with AVX2, two elsewhere): a chunk is whole
groups of four where it can be, as a group with fewer cases costs as much (a chunk of 125
full-model cases of 2000 steps took the CPU time of 128, 7 interleaved rounds)."""


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The cases of a batch on one time grid, with named axes (case, time, state).

    Attributes
    ----------
    t : numpy.ndarray, shape (N + 1,)
        The grid (s).
    state : numpy.ndarray, shape (B, N + 1, 12)
        [eta; nu] of each case (m, rad, m/s, rad/s), angles wrapped to
        (-pi, pi]; NaN after a case's failure.
    thrust : numpy.ndarray, shape (B, N + 1, n_thrusters)
        Commanded thrust (N), zero-order hold, the last row repeating the last;
        one thrust (or profile) given for every case: a read-only view of its rows.
    p : numpy.ndarray, shape (B, P)
        Each case's parameter vector (:func:`uv_casadi.model.parameter_layout`).
    status : tuple of str
        ``"ok"``, ``"nonfinite"`` or ``"euler_singularity"`` per case.
    failure_time : numpy.ndarray, shape (B,)
        Time (s) of a case's first rejected state; NaN for the cases that ran through.
    reason : tuple of str
        Why a case failed, in words ("" for the others).
    meta : dict
        Model, integrator, batch size.
    """

    t: np.ndarray
    state: np.ndarray
    thrust: np.ndarray
    p: np.ndarray
    status: tuple[str, ...]
    failure_time: np.ndarray
    reason: tuple[str, ...]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.state.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """Which cases ran through, shape (B,)."""
        return np.array([s == STATUS_OK for s in self.status])

    def case(self, i: int) -> Trajectory:
        """Case ``i`` as a :class:`Trajectory` (up to its failure, if it failed)."""
        i = check_integer("i", i, minimum=-len(self), maximum=len(self) - 1) % len(self)
        rows = np.isfinite(self.state[i]).all(axis=1)
        keep = int(np.argmin(rows)) if not rows.all() else rows.size
        return Trajectory(
            t=self.t[:keep], state=self.state[i, :keep], thrust=self.thrust[i, :keep],
            meta={**self.meta, "case": i, "status": self.status[i]},
        )  # fmt: skip

    def summary(self) -> Any:
        """One row per case: status, reason, failure time, final pose and speeds.

        Returns
        -------
        pandas.DataFrame
            Columns ``status, reason, failure_time, x, y, z, phi, theta, psi,
            u, v, w, p, q, r`` (the final state; NaN for a failed case),
            ``speed`` (m/s) and ``max_abs_pitch`` (rad).  Needs pandas (the
            ``cluster`` or ``test`` extra).
        """
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - pandas is in the test extra
            raise ImportError(
                "BatchResult.summary() needs pandas: pip install 'uv_casadi[cluster]'"
            ) from exc
        final = self.state[:, -1, :]
        data: dict[str, Any] = {
            "status": list(self.status), "reason": list(self.reason),
            "failure_time": self.failure_time,
        }  # fmt: skip
        for j, name in enumerate(EULER_STATE_NAMES):
            data[name] = final[:, j]
        data["speed"] = np.linalg.norm(final[:, 6:9], axis=1)
        with np.errstate(invalid="ignore"):
            data["max_abs_pitch"] = np.nanmax(np.abs(self.state[:, :, 4]), axis=1)
        return pd.DataFrame(data)

    def to_xarray(self) -> Any:
        """The batch as an ``xarray.Dataset`` with dims (case, time) and one variable per
        state and thrust channel.  Needs xarray (the ``cluster`` or ``test`` extra)."""
        try:
            import xarray as xr
        except ImportError as exc:  # pragma: no cover - xarray is in the test extra
            raise ImportError(
                "BatchResult.to_xarray() needs xarray: pip install 'uv_casadi[cluster]'"
            ) from exc
        coords = {"case": np.arange(len(self)), "time": self.t}
        data: dict[str, tuple[tuple[str, ...], np.ndarray]] = {
            name: (("case", "time"), self.state[:, :, j])
            for j, name in enumerate(EULER_STATE_NAMES)
        }
        for j, name in enumerate(thrust_names(self.thrust.shape[2])):
            data[name] = (("case", "time"), self.thrust[:, :, j])
        data["status"] = (("case",), np.array(self.status))
        data["failure_time"] = (("case",), self.failure_time)
        return xr.Dataset(data, coords=coords, attrs={"model": str(self.meta.get("model"))})


STRUCTURAL_KEYS = (
    "rigid_body.r_g",
    "thrusters.thrust_min",
    "thrusters.thrust_max",
    "thrusters.directions",
    "thrusters.time_constant",
)
"""The entries of ``p`` that :meth:`~uv_casadi.model.vehicle.ParametricModel.check` compares
with the model's structure."""


def check_parameter_rows(model: VehicleModel, p_rows: np.ndarray, name: str = "params") -> None:
    """Check every row of ``p_rows`` as ``model.parametric.check`` would, vectorised.

    NaN and misplaced infinities are found over the whole array at once; the
    structure (centre of gravity at the origin or not, saturation, axial
    thrusters, thrust lag) is checked once per distinct row of its entries.

    Parameters
    ----------
    model : VehicleModel
    p_rows : array (B, P)
    name : str
        The argument's name; a bad row ``i`` is named ``name[i]`` (``name`` when B = 1).

    Raises
    ------
    InputError
        Naming the first bad row.
    """
    layout = model.parametric.layout
    rows = np.asarray(p_rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != layout.size:
        raise InputError(name, f"must have shape (B, {layout.size}), got {rows.shape}")
    b = rows.shape[0]

    def row_name(i: int) -> str:
        return f"{name}[{i}]" if b > 1 else name

    bounded = np.zeros(layout.size, dtype=bool)
    for key in ("thrusters.thrust_min", "thrusters.thrust_max"):
        bounded[layout.entry(key).slice] = True
    bad = np.isnan(rows) | (np.isinf(rows) & ~bounded)
    if bad.any():
        i = int(np.argmax(bad.any(axis=1)))
        model.parametric.check(rows[i], row_name(i))  # raises, in its words
    cols = np.concatenate([np.arange(layout.size)[layout.entry(k).slice] for k in STRUCTURAL_KEYS])
    _, first = np.unique(rows[:, cols], axis=0, return_index=True)
    for i in np.sort(first):
        model.parametric.check(rows[i], row_name(int(i)))


def derive_rows(model: VehicleModel, p_rows: np.ndarray) -> np.ndarray:
    """Each row's derived numbers (``model.parametric.derive_numbers``), in one call.

    Parameters
    ----------
    model : VehicleModel
    p_rows : array (B, P)
        Parameter vectors, checked.

    Returns
    -------
    numpy.ndarray, shape (B, n_numbers)
        Row i the numbers of ``p_rows[i]``: the map of ``derive_numbers`` over the
        rows, evaluated into this array through CasADi's buffers (its inputs and
        outputs are column-major: the (P, B) matrix of the rows is ``p_rows`` in C
        order).  The DM in and out cost 30 ms for 1000 rows; this, 2 ms.
    """
    fn = model.parametric.derive_numbers.map(p_rows.shape[0])
    rows = np.ascontiguousarray(p_rows, dtype=float)
    out = np.empty((rows.shape[0], fn.size1_out(0)))
    buffer, run = fn.buffer()
    # the size comes from the memoryview (CasADi's stubs ask for it; its Python takes two)
    buffer.set_arg(0, rows.data)  # type: ignore[call-arg]
    buffer.set_res(0, out.data)  # type: ignore[call-arg]
    run()
    return out


def simulate_batch(
    model: VehicleModel,
    thrust: Any,
    x0: Any = None,
    params: Any = None,
    t_final: float | None = None,
    dt: float = 0.01,
    *,
    method: str | ButcherTableau = "rk4",
    compiled: bool | None = None,
    workers: int | None = None,
) -> BatchResult:
    """Simulate many cases of one model structure at once.

    Parameters
    ----------
    model : VehicleModel
        Gives the structure, and the vehicle of every case unless ``params``.
    thrust : array (n_thrusters,), (B, n_thrusters) or (B, N, n_thrusters)
        One constant thrust for all, a constant per case, or a profile per case
        (row k held over step k) (N).
    x0 : array (12,) or (B, 12), optional
        Initial [eta; nu] (m, rad, m/s, rad/s); default at rest at the origin.
    params : sequence of VehicleParams, or array (B, P), optional
        Each case's vehicle, of the model's structure; default the model's.
    t_final : float, optional
        Duration (s), a whole number of steps; default 20 s, or N dt for profiles.
    dt : float, optional
        Step (s), default 0.01.
    method, compiled
        As :func:`~uv_casadi.simulation.simulate`.
    workers : int, optional
        Threads running cases (default: the machine's cores), each a few chunks
        of cases, one call into C a chunk.

    Returns
    -------
    BatchResult
        Each case equal to its own :func:`~uv_casadi.simulation.simulate`.

    Raises
    ------
    InputError
        On a bad argument, sizes that do not broadcast, a vehicle of another
        structure, or a batch too big for memory.
    """
    check_instance("model", model, VehicleModel, "from build_model()")
    if compiled is not None and not isinstance(compiled, bool):
        raise InputError("compiled", f"must be True, False or None, got {compiled!r}")
    dt = check_number("dt", dt, unit="s", positive=True)
    n_thr = model.n_thrusters
    layout = model.parametric.layout

    # the batch's vehicles
    if params is None:
        p_rows = model.p[None, :]
    elif isinstance(params, VehicleParams):
        p_rows = params.to_vector()[None, :]
    elif isinstance(params, (list, tuple)) and params and isinstance(params[0], VehicleParams):
        for i, v in enumerate(params):
            check_instance(f"params[{i}]", v, VehicleParams)
        p_rows = np.array([v.to_vector() for v in params])
    else:
        p_rows = np.asarray(params, dtype=float)
        if p_rows.ndim != 2 or p_rows.shape[1] != layout.size:
            raise InputError(
                "params",
                f"must be VehicleParams or parameter vectors of shape (B, {layout.size}), "
                f"got shape {p_rows.shape}",
            )
    # thrust: constant, constant per case, profile per case
    try:
        f = np.asarray(thrust, dtype=float)
    except (TypeError, ValueError):
        raise InputError("thrust", f"must be numbers (N), got {thrust!r}") from None
    if f.ndim not in (1, 2, 3) or f.shape[-1] != n_thr or f.size == 0:
        raise InputError(
            "thrust",
            f"must have shape ({n_thr},), (B, {n_thr}) or (B, N, {n_thr}), got {f.shape}",
        )
    if not np.all(np.isfinite(f)):
        raise InputError("thrust", "must be finite, got a NaN or infinite value")
    if f.ndim == 3:
        n = f.shape[1]
        if t_final is not None and steps_for(check_number("t_final", t_final, unit="s"), dt) != n:
            raise InputError("t_final", f"= {t_final:g} s does not match the profiles' {n} steps")
    else:
        t_final = 20.0 if t_final is None else check_number(
            "t_final", t_final, unit="s", positive=True
        )  # fmt: skip
        n = steps_for(t_final, dt)
    x0_rows = np.zeros((1, 12)) if x0 is None else np.asarray(x0, dtype=float)
    if x0_rows.ndim == 1:
        x0_rows = check_vector("x0", x0_rows, 12)[None, :]
    if x0_rows.ndim != 2 or x0_rows.shape[1] != 12 or not np.all(np.isfinite(x0_rows)):
        raise InputError("x0", f"must be 12 finite numbers or a (B, 12) array, got {x0_rows.shape}")
    sizes = {
        "params": p_rows.shape[0],
        "x0": x0_rows.shape[0],
        "thrust": f.shape[0] if f.ndim >= 2 else 1,
    }
    batch = max(sizes.values())
    for name, size in sizes.items():
        if size not in (1, batch):
            raise InputError(
                name, f"has {size} cases where the others have {batch}: sizes must be 1 or B"
            )
    one_thrust = f.ndim == 1 or f.shape[0] == 1  # every case's
    workers = (
        os.cpu_count() or 1 if workers is None else check_integer("workers", workers, minimum=1)
    )
    check_memory(
        "thrust" if f.ndim == 3 else "t_final",
        8.0 * batch * (n + 1) * (12 + (0 if one_thrust else n_thr))
        + 8.0 * workers * (n + 1) * (model.n_states + 12),
        f"{batch} cases of {n} steps",
    )
    check_parameter_rows(model, p_rows, "params")

    rollout = make_rollout(model, method, compiled)
    numbers = derive_rows(model, p_rows)
    state_out = np.empty((batch, n + 1, 12))  # each case writes its rows; NaN after a failure
    shared_thrust = None  # one thrust or profile for all: its rows once, the result a view
    if one_thrust:
        shared_thrust = np.empty((1, n + 1, n_thr))
        if f.ndim == 3:
            shared_thrust[0, :n], shared_thrust[0, n] = f[0], f[0, -1]
        else:
            shared_thrust[0] = f.reshape(-1)
        thrust_out = np.broadcast_to(shared_thrust, (batch, n + 1, n_thr))
    else:
        thrust_out = np.empty((batch, n + 1, n_thr))
    status = [STATUS_OK] * batch
    reason = [""] * batch
    failure_time = np.full(batch, np.nan)
    euler = model.kinematics == "euler"

    # each distinct initial state in the model's form once (one for a shared x0)
    starts = np.array([model.model_state(e) for e in x0_rows], dtype=float)
    # a case starting at the Euler singularity is not run (simulate refuses its x0)
    refused = np.array([euler and abs(math.cos(e[4])) < EULER_COS_THETA_MIN for e in x0_rows])

    def case_of(rows: np.ndarray, i: int) -> Any:
        return rows[i if rows.shape[0] > 1 else 0]

    def fill(a: int, b: int) -> None:
        """Thrust rows of cases a..b-1: row k acts over step k, the last repeats the last."""
        if shared_thrust is not None:
            return  # the view
        if f.ndim == 2:
            thrust_out[a:b] = f[a:b, None, :]
        else:
            thrust_out[a:b, :n] = f[a:b]
            thrust_out[a:b, n] = f[a:b, -1]

    def finish(i: int, n_done: int, states: np.ndarray | None) -> None:
        """Case i's status from its steps done and, with Euler kinematics and its model
        ``states`` given, its pitch; NaN after its last accepted row."""
        done = n_done
        if (
            euler
            and states is not None
            and (k := singular_row(states[: n_done + 1, 4])) is not None
        ):
            done = k - 1
            status[i], failure_time[i] = STATUS_SINGULAR, k * dt
            reason[i] = f"Euler kinematics singular: |theta| near 90 deg at t = {k * dt:.4g} s"
        if status[i] == STATUS_OK and n_done < n:
            status[i], failure_time[i] = STATUS_NONFINITE, (n_done + 1) * dt
            reason[i] = f"the state became non-finite at t = {(n_done + 1) * dt:.4g} s"
        state_out[i, max(done, 0) + 1 :] = np.nan

    def refuse(i: int) -> None:
        status[i], reason[i], failure_time[i] = STATUS_SINGULAR, "x0 at theta = +-90 deg", 0.0
        state_out[i] = np.nan

    if rollout.is_compiled:
        # chunks of cases, each one C call that runs its cases with Python's lock released and
        # writes their Euler states, angles wrapped, straight into state_out
        kernel = rollout.kernel
        done = np.zeros(batch, dtype=np.int64)
        extent = np.zeros(batch)
        skip = np.broadcast_to(refused, (batch,)) if refused.any() else None
        threads = min(workers, batch)
        size = batch if threads == 1 else -(-batch // (4 * threads))  # a few chunks a thread
        size = -(-size // LANES) * LANES  # whole groups of cases side by side
        cap = CHUNK_STEPS // n
        size = max(1, min(size, cap // LANES * LANES if cap >= LANES else cap))

        def run_chunk(a: int) -> None:
            b = min(a + size, batch)
            fill(a, b)

            def rows(arr: np.ndarray) -> np.ndarray:
                return arr if arr.shape[0] == 1 else arr[a:b]

            f_rows = thrust_out[a:b] if shared_thrust is None else shared_thrust
            done[a:b], ext = kernel.run_batch(
                rows(starts), f_rows, dt, rows(numbers), state_out[a:b],
                skip=None if skip is None else skip[a:b], wrap_angles=True,
                watch=4 if euler else None,
            )  # fmt: skip
            if ext is not None:
                extent[a:b] = ext

        if threads == 1:
            for a in range(0, batch, size):
                run_chunk(a)
        else:
            pool = ThreadPoolExecutor(max_workers=threads)
            try:
                list(pool.map(run_chunk, range(0, batch, size)))
            finally:  # on an interrupt, the chunks not started are dropped
                pool.shutdown(wait=True, cancel_futures=True)
        ran = np.ones(batch, dtype=bool) if skip is None else ~skip
        for i in np.flatnonzero(~ran).tolist():
            refuse(i)
        # the Euler cases whose pitch came near 90 deg: run again for their model states
        # (the C loop kept only the Euler ones), and checked as simulate checks them
        near = np.flatnonzero(ran & ~(extent < PITCH_CLEAR)) if euler else np.zeros(0, int)
        for i in near.tolist():
            states, _, n_done = kernel(
                case_of(starts, i), thrust_out[i, :n], dt, case_of(numbers, i)
            )
            finish(i, n_done, states)
        short = ran & (done < n)
        short[near] = False
        for i in np.flatnonzero(short).tolist():
            finish(i, int(done[i]), None)
    else:  # the interpreter: one case at a time
        fill(0, batch)
        for i in range(batch):
            if refused[i if refused.size > 1 else 0]:
                refuse(i)
                continue
            res = rollout.run_numbers(
                case_of(starts, i), thrust_out[i, :n], dt, case_of(numbers, i)
            )
            rows = state_out[i, : res.n_done + 1]
            rows[:] = res.euler_states
            rows[:, 3:6] = wrap_angle(rows[:, 3:6])
            finish(i, res.n_done, res.states)
    if p_rows.shape[0] == 1 and batch > 1:
        p_rows = np.repeat(p_rows, batch, axis=0)
    meta = {
        "model": model.describe(),
        "integrator": {"method": rollout.tableau.name, "dt": dt, "steps": n,
                       "compiled": rollout.is_compiled},
        "batch": batch,
    }  # fmt: skip
    return BatchResult(
        t=np.arange(n + 1) * dt, state=state_out, thrust=thrust_out, p=p_rows,
        status=tuple(status), failure_time=failure_time, reason=tuple(reason), meta=meta,
    )  # fmt: skip
