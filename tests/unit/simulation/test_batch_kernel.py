"""simulate_batch's compiled path: chunks of cases in one C call (uv_rollout_batch), each case
what its own call of the rollout gives; failures found per case, whatever the chunking."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from uv_casadi import (
    EulerSingularityError,
    NonFiniteStateError,
    VehicleParams,
    build_model,
    simulate,
)
from uv_casadi.errors import CompilerWarning
from uv_casadi.simulation import PAPER_CASES, Rollout, simulate_batch
from uv_casadi.simulation import batch as batch_module
from uv_casadi.simulation import compiled as compiled_module
from uv_casadi.simulation.batch import derive_rows
from uv_casadi.simulation.compiled import compile_rollout, simd_step
from uv_casadi.simulation.integrators import numbers_step, step_variants

SAME = 1e-12


def vehicle_rows(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = VehicleParams()
    am = base.added_mass_diagonal
    return np.array([
        base.replace(cd_axial=float(rng.normal(0.3, 0.03)),
                     added_mass=tuple(float(a) for a in am * rng.uniform(0.9, 1.1, 6))).to_vector()
        for _ in range(n)
    ])  # fmt: skip


def test_run_batch_equals_one_call_per_case() -> None:
    model = build_model(terms="full")
    kernel = Rollout(model, compiled=True).kernel
    rows = vehicle_rows(5, 11)
    numbers = np.array([model.parametric.derive_numbers(r) for r in rows]).reshape(5, -1)
    rng = np.random.default_rng(12)
    thrust = rng.uniform(5, 30, size=(5, 50, 4))
    x0 = np.zeros((5, 12))
    x0[:, 5] = rng.uniform(-3, 3, 5)  # yaw near +-pi: the wrapping is exercised
    x0[:, 6] = rng.uniform(0, 1, 5)
    starts = np.array([model.model_state(e) for e in x0])
    skip = np.array([False, False, True, False, False])
    out = np.full((5, 51, 12), -7.0)
    done, extent = kernel.run_batch(
        starts, thrust, 0.01, numbers, out, skip=skip, wrap_angles=True, watch=4
    )
    assert done.tolist() == [50, 50, 0, 50, 50] and extent is not None
    assert np.all(out[2] == -7.0)  # a skipped case's rows are left as they were
    for i in (0, 1, 3, 4):
        _, euler, n_done = kernel(
            starts[i], thrust[i], 0.01, numbers[i], wrap_angles=True, watch=4,
            extent_out=(box := np.zeros(1)),
        )  # fmt: skip
        assert n_done == 50 and extent[i] == box[0]
        np.testing.assert_array_equal(out[i], euler)
    # one row of thrust, of state0 and of numbers: every case's (strides of zero)
    shared = np.empty((3, 51, 12))
    done, extent = kernel.run_batch(starts[:1], thrust[:1], 0.01, numbers[:1], shared)
    assert done.tolist() == [50] * 3 and extent is None
    _, euler, _ = kernel(starts[0], thrust[0], 0.01, numbers[0])
    for i in range(3):
        np.testing.assert_array_equal(shared[i], euler)
    with pytest.raises(ValueError, match="numbers"):
        kernel.run_batch(starts, thrust, 0.01, numbers[:2], out)


def test_chunks_and_threads_do_not_change_a_case(monkeypatch: pytest.MonkeyPatch) -> None:
    model = build_model(terms="full")
    rows = vehicle_rows(11, 13)
    thrust = np.random.default_rng(14).uniform(5, 30, size=(11, 4))
    one = simulate_batch(model, thrust, params=rows, t_final=1.0, workers=1)  # one chunk
    for steps, workers in ((2**20, 2), (2**20, 3), (2**20, 16), (250, 1), (250, 2), (50, 1)):
        monkeypatch.setattr(batch_module, "CHUNK_STEPS", steps)  # 250: chunks of 2 cases
        many = simulate_batch(model, thrust, params=rows, t_final=1.0, workers=workers)
        np.testing.assert_array_equal(many.state, one.state)
        np.testing.assert_array_equal(many.thrust, one.thrust)
    own = simulate(build_model(VehicleParams.from_vector(rows[7]), terms="full"), thrust[7],
                   t_final=1.0)  # fmt: skip
    np.testing.assert_allclose(one.state[7], own.state, rtol=SAME, atol=SAME)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_case_that_goes_non_finite_is_marked_where_simulate_stops(compiled: bool) -> None:
    # RK4 with dt = 1 s is unstable for the quadratic drag at 10 m/s (the state overflows),
    # not at rest or at 0.5 m/s under 1 N a thruster
    model = build_model(terms="full")
    x0 = np.zeros((3, 12))
    x0[:, 6] = [0.0, 10.0, 0.5]
    thrust = np.ones(4)
    batch = simulate_batch(model, thrust, x0=x0, t_final=20.0, dt=1.0, compiled=compiled,
                           workers=2)  # fmt: skip
    assert batch.status == ("ok", "nonfinite", "ok")
    with pytest.raises(NonFiniteStateError) as info:
        simulate(model, thrust, t_final=20.0, dt=1.0, x0=x0[1], compiled=compiled)
    assert batch.failure_time[1] == info.value.time and "non-finite" in batch.reason[1]
    partial = info.value.trajectory
    assert partial is not None
    np.testing.assert_allclose(batch.case(1).state, partial.state, rtol=SAME, atol=SAME)
    assert np.isnan(batch.state[1, len(partial) :]).all()
    for i in (0, 2):
        own = simulate(model, thrust, t_final=20.0, dt=1.0, x0=x0[i], compiled=compiled)
        np.testing.assert_allclose(batch.state[i], own.state, rtol=SAME, atol=SAME)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_case_starting_at_the_singularity_is_refused_alone(compiled: bool) -> None:
    model = build_model(terms="full", kinematics="euler")
    x0 = np.zeros((3, 12))
    x0[:, 4] = [0.1, np.pi / 2, -0.2]
    batch = simulate_batch(model, PAPER_CASES["case2"], x0=x0, t_final=2.0, compiled=compiled,
                           workers=2)  # fmt: skip
    assert batch.status == ("ok", "euler_singularity", "ok")
    with pytest.raises(EulerSingularityError) as info:
        simulate(model, PAPER_CASES["case2"], t_final=2.0, x0=x0[1])
    assert batch.failure_time[1] == info.value.time == 0.0 and np.isnan(batch.state[1]).all()
    np.testing.assert_array_equal(batch.thrust[1], batch.thrust[0])
    for i in (0, 2):
        own = simulate(model, PAPER_CASES["case2"], t_final=2.0, x0=x0[i], compiled=compiled)
        np.testing.assert_allclose(batch.state[i], own.state, rtol=SAME, atol=SAME)


@pytest.mark.parametrize("kinematics", ["quaternion", "euler"])
def test_cases_side_by_side_have_each_its_own_bits(kinematics: str) -> None:
    """The batch library runs the cases of a variant side by side, one a lane of each
    vector: each case's rows, steps done and extent are those of its own call of the scalar
    loop (and of a batch through the scalar library), bit for bit, whatever its neighbours:
    cases of every variant interleaved, an odd count, a case that goes non-finite mid-run
    (NaN thrust) beside one that runs through, a skipped case."""
    model = build_model(terms="full", kinematics=kinematics)
    structure = model.parametric
    step = numbers_step(model)
    variants = step_variants(model)
    assert all(simd_step(fn, "s") is not None for fn in [step] + [v for _, v, _ in variants])
    at = structure.derived.slice_of("current").start
    batch_kernel = Rollout(model, compiled=True).kernel
    scalar = compile_rollout(step, model.to_euler_state, at, variants)  # batch=False
    assert batch_kernel is not None and batch_kernel.library != scalar.library
    base = VehicleParams()
    params = [
        base, base.replace(current=(0.3, -0.1, 0.0)), base.replace(buoyancy=310.0),
        base.replace(cd_axial=0.33, current=(0.0, 0.2, 0.0)), base.replace(cd_axial=0.27),
        base.replace(buoyancy=305.0, current=(0.1, 0.1, 0.1)), base, base.replace(cd_axial=0.31),
        base.replace(current=(-0.2, 0.0, 0.1)),
    ]  # fmt: skip
    count, n = len(params), 120
    numbers = np.array([build_model(p, terms="full", kinematics=kinematics).numbers
                        for p in params])  # fmt: skip
    assert {batch_kernel.variant_for(num) for num in numbers} == set(batch_kernel.variants)
    rng = np.random.default_rng(21)
    thrust = rng.uniform(5, 30, size=(count, n, 4))
    thrust[4, 60:] = np.nan  # case 4 goes non-finite at step 60
    x0 = np.zeros((count, 12))
    x0[:, 3:6] = rng.uniform(-0.4, 0.4, (count, 3))
    x0[:, 5] += 2.9  # yaw near pi: the wrapping is exercised
    x0[:, 6:] = rng.normal(0, 0.4, (count, 6))
    starts = np.array([model.model_state(e) for e in x0])
    skip = np.zeros(count, dtype=bool)
    skip[6] = True
    watch = 4
    outs = []
    for kernel in (batch_kernel, scalar):
        out = np.full((count, n + 1, 12), -7.0)
        done, extent = kernel.run_batch(
            starts, thrust, 0.01, numbers, out, skip=skip, wrap_angles=True, watch=watch
        )
        outs.append((out, done, extent))
    (out, done, extent), (out_s, done_s, extent_s) = outs
    np.testing.assert_array_equal(out, out_s)
    np.testing.assert_array_equal(done, done_s)
    assert extent is not None and extent_s is not None
    np.testing.assert_array_equal(extent[~skip], extent_s[~skip])
    assert done.tolist() == [n] * 4 + [60] + [n, 0] + [n] * 2
    assert np.all(out[6] == -7.0)
    for i in np.flatnonzero(~skip):
        _, euler, n_done = scalar(
            starts[i], thrust[i], 0.01, numbers[i], wrap_angles=True, watch=watch,
            extent_out=(box := np.zeros(1)),
        )  # fmt: skip
        assert n_done == done[i] and extent[i] == box[0]
        rows = n_done + 2 if n_done < n else n + 1  # the first non-finite row is written too
        np.testing.assert_array_equal(out[i, :rows], euler[:rows])
        assert np.all(out[i, rows:] == -7.0)


def test_an_operation_without_a_vector_form_keeps_the_scalar_step() -> None:
    x = ca.SX.sym("x", 2)
    plain = ca.Function("plain", [x], [ca.vertcat(ca.atan2(x[0], x[1]), ca.fabs(x[0]) * 2)])
    assert "atan2(a" in (simd_step(plain, "v") or "")
    odd = ca.Function("odd", [x], [ca.erfinv(x[0]) + x[1]])
    assert simd_step(odd, "v") is None
    y = ca.MX.sym("y")
    assert simd_step(ca.Function("graph", [y], [ca.sin(y)]), "v") is None  # not an SXFunction


def test_one_thrust_for_every_case_is_held_once() -> None:
    """One thrust (or profile) for every case: the result's thrust is a read-only view of its
    rows, the kernel runs every case on one copy of them, and the states are those of the
    same thrust given case by case (the rows materialised), to the bit."""
    model = build_model(terms="full")
    rows = vehicle_rows(5, 31)
    f = np.array([14.0, 21.0, 33.0, 22.0])
    profile = np.random.default_rng(32).uniform(5, 30, size=(1, 100, 4))
    for one, per_case in ((f, np.tile(f, (5, 1))), (profile, np.repeat(profile, 5, axis=0))):
        shared = simulate_batch(model, one, params=rows, t_final=1.0, workers=2)
        each = simulate_batch(model, per_case, params=rows, t_final=1.0, workers=2)
        assert not shared.thrust.flags.writeable and each.thrust.flags.writeable
        np.testing.assert_array_equal(shared.thrust, each.thrust)
        np.testing.assert_array_equal(shared.state, each.state)
        np.testing.assert_array_equal(shared.case(3).thrust, each.case(3).thrust)


def test_the_rows_numbers_are_each_vehicles_own() -> None:
    """derive_rows (the map of derive_numbers evaluated into numpy through CasADi's buffers)
    gives each row the numbers its own vehicle's model holds, to the bit."""
    rows = vehicle_rows(7, 41)
    numbers = derive_rows(build_model(terms="full"), rows)
    assert numbers.shape[0] == 7 and numbers.flags.c_contiguous
    for i, r in enumerate(rows):
        own = build_model(VehicleParams.from_vector(r), terms="full").numbers
        np.testing.assert_array_equal(numbers[i], own)
    one = derive_rows(build_model(terms="full"), rows[3:4])
    np.testing.assert_array_equal(one[0], numbers[3])


def test_vector_code_that_does_not_compile_leaves_the_scalar_library(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    model = build_model(terms="restoring")
    step, variants = numbers_step(model), step_variants(model)
    at = model.parametric.derived.slice_of("current").start
    monkeypatch.setattr(compiled_module, "simd_step", lambda fn, name: f"{name} is not C;")
    with pytest.warns(CompilerWarning, match="one by one"):
        kernel = compile_rollout(step, model.to_euler_state, at, variants, batch=True)
    monkeypatch.undo()
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    scalar = compile_rollout(step, model.to_euler_state, at, variants)  # from the cache
    assert kernel.library == scalar.library
    numbers = np.tile(model.numbers, (3, 1))
    out = np.empty((3, 51, 12))
    done, _ = kernel.run_batch(model.model_state(np.zeros(12))[None], np.ones((1, 50, 4)),
                               0.01, numbers, out)  # fmt: skip
    assert done.tolist() == [50] * 3
