"""closed_loop's estimator, :func:`uv_casadi.control.default_estimator`."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import build_model
from uv_casadi.closedloop import DEFAULT_PROCESS_NOISE
from uv_casadi.control import (
    MISMATCH_MODEL_ERROR,
    NonlinearMPC,
    Reference,
    closed_loop,
    default_estimator,
    draw_plant,
)
from uv_casadi.errors import InputError


def test_closed_loop_s_default_is_default_estimator_started_at_the_known_state() -> None:
    """Two paths, one run: closed_loop without an estimator and with default_estimator(model,
    x0) give the same estimates bit for bit; the filter is calm-sea noise plus 20 % of the
    model's accelerations."""
    model = build_model(terms="full")
    x0 = np.zeros(12)
    x0[:3] = (0.5, -0.2, 1.0)
    ekf = default_estimator(model, x0)
    assert ekf.model_error == MISMATCH_MODEL_ERROR == (0.2, 0.2)
    assert tuple(ekf.process_noise) == tuple(DEFAULT_PROCESS_NOISE)
    np.testing.assert_array_equal(ekf.estimate0, x0)
    runs = []
    for estimator in (None, ekf):
        plant, _ = draw_plant(model.params, 1, disturbance=(0.0,) * 6)
        mpc = NonlinearMPC(model, Reference.hold([1.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
        runs.append(closed_loop(mpc, plant, sensors="default", estimator=estimator,
                                t_final=1.0, x0=x0, seed=4))  # fmt: skip
    np.testing.assert_array_equal(runs[0].estimate, runs[1].estimate)
    assert runs[0].meta["estimator"]["model_error"] == [0.2, 0.2]


def test_bad_arguments_are_named() -> None:
    model = build_model(terms="full")
    with pytest.raises(InputError) as err:
        default_estimator(model, [0.0] * 6)
    assert err.value.argument == "x0"
    with pytest.raises(InputError) as err:
        default_estimator("full")  # type: ignore[arg-type]
    assert err.value.argument == "model"
