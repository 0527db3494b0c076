"""Runge-Kutta steps and rollouts: exactness, convergence order, compiled = interpreted."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uv_casadi import CompilerWarning, VehicleModel, VehicleParams, make_step
from uv_casadi.simulation import EULER, METHODS, MIDPOINT, RK4, ROLLOUTS, Rollout, make_rollout

AGREE_REL = 1e-12  # compiled vs interpreted
ROUNDING = 1e-12
ROUNDING_SUM = 1e-15  # sums of a tableau's coefficients
SURGE_ABS = 1e-13  # x and u near t = 0, where the relative error means nothing
ORDER_TOL = 0.3  # measured order within this of the method's


def surge_thrust(params: VehicleParams, level: float = 10.0) -> np.ndarray:
    """f1 = f2 = a, f3 = f4 = b with zero pitch and yaw moment."""
    d, h = params.d, params.h_thruster
    b = level * (d + h / 2) / (d - h / 2)
    return np.array([level, level, b, b])


def test_tableaux_are_consistent() -> None:
    for tab in METHODS.values():
        assert sum(tab.b) == pytest.approx(1.0, rel=0, abs=ROUNDING_SUM)
        for ci, row in zip(tab.c, tab.a, strict=True):
            assert sum(row) == pytest.approx(ci, rel=0, abs=ROUNDING_SUM)
    assert RK4.order == 4 and MIDPOINT.order == 2 and EULER.order == 1


def test_step_function_is_named(models: dict[tuple[str, str], VehicleModel]) -> None:
    step = make_step(models[("restoring", "quaternion")])
    assert step.name() == "rk4_step"
    assert step.name_in() == ["state", "thrust", "dt"]
    assert step.name_out() == ["next_state", "euler_state"]
    assert not step.has_free()


@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
@pytest.mark.parametrize("compiled", [False, True])
def test_pure_surge_is_exact(
    models: dict[tuple[str, str], VehicleModel],
    params: VehicleParams,
    kinematics: str,
    compiled: bool,
) -> None:
    """x(t) = a t^2 / 2: RK4 integrates a quadratic exactly, to rounding."""
    model = models[("ideal", kinematics)]
    f = surge_thrust(params)
    n, dt = 500, 0.01
    res = Rollout(model, compiled=compiled).run(
        model.model_state(np.zeros(12)), np.tile(f, (n, 1)), dt
    )
    t = np.arange(n + 1) * dt
    a = f.sum() / params.mass
    np.testing.assert_allclose(res.euler_states[:, 0], a * t**2 / 2, rtol=ROUNDING, atol=SURGE_ABS)
    np.testing.assert_allclose(res.euler_states[:, 6], a * t, rtol=ROUNDING, atol=SURGE_ABS)
    assert np.max(np.abs(res.euler_states[:, [1, 2, 3, 4, 5, 7, 8, 9, 10, 11]])) < ROUNDING


@pytest.mark.parametrize("compiled", [False, True])
def test_rest_stays_at_rest(models: dict[tuple[str, str], VehicleModel], compiled: bool) -> None:
    for model in models.values():
        res = Rollout(model, compiled=compiled).run(
            model.model_state(np.zeros(12)), np.zeros((300, 4)), 0.01
        )
        assert np.all(res.euler_states == 0.0)


@pytest.mark.parametrize(("method", "order"), [("rk4", 4), ("midpoint", 2), ("euler", 1)])
def test_measured_order_of_convergence(
    models: dict[tuple[str, str], VehicleModel], method: str, order: int
) -> None:
    """Halving dt divides the error by 2^order (error against a fine reference)."""
    model = models[("restoring", "quaternion")]
    x0 = model.model_state(np.array([0, 0, 0, 0.3, -0.2, 0.5, 1.0, 0.2, -0.1, 0.4, -0.3, 0.6]))
    f = np.array([14.0, 21.0, 33.0, 22.0])
    t_end = 2.0
    roll = Rollout(model, method=method, compiled=True)
    ref_dt = 0.0005 if order > 1 else 0.00005
    ref = roll.run(x0, np.tile(f, (round(t_end / ref_dt), 1)), ref_dt).euler_states[-1]
    dts = [0.08, 0.04, 0.02, 0.01] if order > 1 else [0.02, 0.01, 0.005, 0.0025]
    errors = []
    for dt in dts:
        end = roll.run(x0, np.tile(f, (round(t_end / dt), 1)), dt).euler_states[-1]
        errors.append(np.max(np.abs(end - ref)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - order) < ORDER_TOL), (errors, orders)


@pytest.mark.parametrize("kinematics", ["euler", "quaternion"])
def test_compiled_equals_interpreted(
    models: dict[tuple[str, str], VehicleModel], kinematics: str
) -> None:
    model = models[("restoring", kinematics)]
    x0 = model.model_state(np.array([1, -2, 3, 0.2, 0.1, -0.4, 0.5, 0.1, 0.0, 0.2, 0.1, -0.3]))
    rng = np.random.default_rng(0)
    thrust = rng.uniform(-20, 40, size=(1500, 4))
    a = Rollout(model, compiled=True)
    b = Rollout(model, compiled=False)
    assert a.is_compiled and not b.is_compiled
    ra, rb = a.run(x0, thrust, 0.01), b.run(x0, thrust, 0.01)
    for xa, xb in ((ra.states, rb.states), (ra.euler_states, rb.euler_states)):
        assert np.max(np.abs(xa - xb)) <= AGREE_REL * np.max(np.abs(xb))


def test_rollouts_are_kept_in_a_bounded_cache(models: dict[tuple[str, str], VehicleModel]) -> None:
    model = models[("ideal", "quaternion")]
    assert make_rollout(model, "rk4", True) is make_rollout(model, "rk4", True)
    assert make_rollout(model, "rk4", False) is not make_rollout(model, "rk4", True)
    assert make_rollout(model, "rk4", True) is not make_rollout(
        models[("ideal", "euler")], "rk4", True
    )
    pairs = [(key, method, c) for key in models for method in METHODS for c in (False, True)]
    assert len(pairs) > ROLLOUTS.maxsize  # more than it keeps
    for key, method, c in pairs:
        make_rollout(models[key], method, c)
    assert len(ROLLOUTS) == ROLLOUTS.maxsize


def test_no_compiler_falls_back_with_a_warning(
    models: dict[tuple[str, str], VehicleModel], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    model: VehicleModel = models[("restoring", "euler")]
    with pytest.warns(CompilerWarning, match="interpreted"):
        roll = Rollout(model, compiled=True)
    assert not roll.is_compiled
    x0 = np.zeros(12)
    f = np.tile([14.0, 21.0, 33.0, 22.0], (100, 1))
    np.testing.assert_array_equal(
        roll.run(x0, f, 0.01).states, Rollout(model, compiled=False).run(x0, f, 0.01).states
    )


def test_second_process_pays_no_compilation(
    models: dict[tuple[str, str], VehicleModel], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The library is cached on disk: a new process loads it with no compiler at all."""
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    assert Rollout(models[("restoring", "quaternion")], compiled=True).is_compiled
    libs = sorted(p.name for p in tmp_path.iterdir())  # the library and its digest
    assert len(libs) == 2 and libs[0].endswith(".so") and libs[1] == libs[0] + ".sha256"
    # the same model, built again in a new process where any compilation would fail
    env = {**os.environ, "UV_CASADI_CACHE_DIR": str(tmp_path), "CC": "/nonexistent/cc"}
    code = (
        "import warnings; warnings.simplefilter('error');"
        "from uv_casadi import build_model; from uv_casadi.simulation import Rollout;"
        "r = Rollout(build_model(terms='restoring'), compiled=True); print(r.is_compiled)"
    )
    second = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    assert second.stdout.strip() == "True", second.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == libs
