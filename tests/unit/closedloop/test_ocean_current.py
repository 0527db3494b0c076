"""The plant's current: constant, a random walk, a Gauss-Markov process; exact on the grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from uv_casadi import InputError
from uv_casadi.closedloop import OceanCurrent

CHI2_PROBABILITY = 0.999  # two-sided band for the variance checks


def variance_band(n: int, variance: float) -> tuple[float, float]:
    """Where the sample variance of n zero-mean normal draws falls with CHI2_PROBABILITY."""
    lo, hi = chi2.ppf([(1 - CHI2_PROBABILITY) / 2, (1 + CHI2_PROBABILITY) / 2], n)
    return variance * lo / n, variance * hi / n


def test_constant_current_is_held() -> None:
    cur = OceanCurrent((0.2, -0.1, 0.05))
    rows = cur.profile(50, 0.1, np.random.default_rng(0))
    assert rows.shape == (51, 3)
    np.testing.assert_array_equal(rows, np.tile([0.2, -0.1, 0.05], (51, 1)))
    assert cur.is_constant


def test_random_walk_increments_have_the_stated_intensity() -> None:
    walk, dt, n = 0.003, 0.05, 20000
    rows = OceanCurrent((0.1, 0.2, 0.0), walk=walk).profile(n, dt, np.random.default_rng(1))
    steps = np.diff(rows[:, :2], axis=0).ravel()
    lo, hi = variance_band(steps.size, walk**2 * dt)
    assert lo < np.mean(steps**2) < hi
    np.testing.assert_array_equal(rows[:, 2], 0.0)  # the vertical current does not wander
    np.testing.assert_array_equal(rows[0], [0.1, 0.2, 0.0])


def test_gauss_markov_is_the_exact_discretisation() -> None:
    """dev_{k+1} = a dev_k + s xi: the residuals have variance walk^2 tau (1 - a^2) / 2."""
    walk, tau, dt, n = 0.01, 20.0, 0.1, 20000
    mean = np.array([0.2, -0.1])
    rows = OceanCurrent(
        (float(mean[0]), float(mean[1]), 0.0), walk=walk, correlation_time=tau
    ).profile(n, dt, np.random.default_rng(2))
    dev = rows[:, :2] - mean
    a = math.exp(-dt / tau)
    resid = (dev[1:] - a * dev[:-1]).ravel()
    lo, hi = variance_band(resid.size, walk**2 * tau * (1 - a * a) / 2)
    assert lo < np.mean(resid**2) < hi


def test_a_walk_cut_into_pieces_draws_what_one_piece_does() -> None:
    cur = OceanCurrent((0.1, 0.0, 0.0), walk=0.002)
    whole = cur.profile(30, 0.1, np.random.default_rng(3))
    rng = np.random.default_rng(3)
    first = cur.profile(10, 0.1, rng)
    second = cur.profile(20, 0.1, rng, start=first[-1])
    np.testing.assert_allclose(np.vstack([first, second[1:]]), whole, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"velocity": (0.1, 0.2)}, "OceanCurrent.velocity"),
        ({"velocity": (0.1, math.nan, 0.0)}, "OceanCurrent.velocity"),
        ({"walk": -0.1}, "OceanCurrent.walk"),
        ({"correlation_time": 0.0}, "OceanCurrent.correlation_time"),
    ],
)
def test_bad_fields_are_named(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InputError) as err:
        OceanCurrent(**kwargs)  # type: ignore[arg-type]
    assert err.value.argument == argument
