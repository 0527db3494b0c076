"""Plant, sensors and estimator together: the current found within 2 cm/s, NEES in its band.

The claims of ``docs/estimation.md`` are these tests: the seeded Monte Carlo
of matched plants (the current estimate within 0.02 m/s after 10 s and
staying there; the NEES of 50 runs inside its 95 % chi-square band), and the
biases of mismatched plants, measured here and compared with the table of
the docs.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.stats import chi2

from uv_casadi import InputError, NonFiniteStateError, Trajectory, VehicleModel, VehicleParams
from uv_casadi.analysis import Autopilot
from uv_casadi.closedloop import (
    DEFAULT_CURRENT_NOISE,
    ClosedLoopResult,
    ExtendedKalmanFilter,
    OceanCurrent,
    Plant,
    run_closed_loop,
)

from .manoeuvres import Zigzag

DOCS = Path(__file__).resolve().parents[3] / "docs" / "estimation.md"

PLANT_DT = 0.02  # s: five plant steps per control period
PERIOD = 0.1  # s
RUN_TIME = 30.0  # s
N_RUNS = 50
CURRENT_TOL = 0.02  # m/s: the bound on |current estimate - truth|
CONVERGED = 10.0  # s: from then on the bound holds
NEES_PROBABILITY = 0.95  # the two-sided chi-square band
IN_BAND_FRACTION = 0.9  # of the control times, the run-averaged NEES inside the band
BIAS_TOL = 0.003  # m/s: measured bias against the table of the docs (rounded to 1 mm/s)
CLOSED_FORM_TOL = 0.01  # m/s: straight-track bias against (U - c)(1 - sqrt(k / g))
GATE_REJECTED_MAX = 0.003  # fraction of the samples the 0.999 gate rejects (expected 0.001)
PERFECT_TOL = 1e-6  # m, rad, m/s, rad/s: the estimate of the states under perfect sensors


def nees_band(n_runs: int, dof: int) -> tuple[float, float]:
    """The NEES averaged over n_runs runs lies here with NEES_PROBABILITY (chi-square)."""
    tail = (1 - NEES_PROBABILITY) / 2
    lo, hi = chi2.ppf([tail, 1 - tail], n_runs * dof)
    return float(lo / n_runs), float(hi / n_runs)


@dataclass
class MonteCarlo:
    currents: np.ndarray  # (N_RUNS, 3) the true currents at t = 0
    results: list[ClosedLoopResult]


@pytest.fixture(scope="module")
def monte_carlo(full_model: VehicleModel, pilot: Autopilot) -> MonteCarlo:
    """50 seeded runs on matched plants: currents of 0.1-0.3 m/s in any horizontal direction.

    The plant is the controller's vehicle; what the filter does not know is
    the current (which wanders as the filter assumes: a random walk of
    DEFAULT_CURRENT_NOISE) and the disturbance (the filter's process noise).
    """
    rng = np.random.default_rng(2024)
    speed = rng.uniform(0.1, 0.3, N_RUNS)
    heading = rng.uniform(0.0, 2 * np.pi, N_RUNS)
    currents = np.column_stack([speed * np.cos(heading), speed * np.sin(heading), np.zeros(N_RUNS)])
    pilot.heading = 0.0
    law = Zigzag(pilot, math.radians(60.0), 7.5)
    x0 = pilot.trim.state.copy()
    results = []
    for i, c in enumerate(currents):
        plant = Plant(
            full_model.params, current=OceanCurrent(tuple(c), walk=DEFAULT_CURRENT_NOISE),
            dt=PLANT_DT,
        )  # fmt: skip
        ekf = ExtendedKalmanFilter(full_model)
        results.append(
            run_closed_loop(plant, "default", ekf, law, RUN_TIME, period=PERIOD, x0=x0, seed=i)
        )
    return MonteCarlo(currents=currents, results=results)


def test_current_estimate_comes_within_2_cm_s_and_stays(monte_carlo: MonteCarlo) -> None:
    for c, res in zip(monte_carlo.currents, monte_carlo.results, strict=True):
        err = np.linalg.norm(res.current_error(), axis=1)
        assert err[0] >= 0.1 - 1e-12  # the prior knows nothing of the current
        late = res.t >= CONVERGED
        assert np.max(err[late]) < CURRENT_TOL, (c, np.max(err[late]))
        assert np.all(np.isfinite(res.estimate))


def test_nees_of_50_runs_lies_in_its_chi_square_band(monte_carlo: MonteCarlo) -> None:
    results = monte_carlo.results
    n_states = results[0].estimate.shape[1]
    assert len(results) >= 50 and n_states == 14
    nees = np.mean([r.nees() for r in results], axis=0)  # (n_times,)
    lo, hi = nees_band(len(results), n_states)
    inside = (nees >= lo) & (nees <= hi)
    assert np.mean(inside) >= IN_BAND_FRACTION, (np.mean(inside), lo, hi)
    assert lo <= np.mean(nees) <= hi
    # the current's own (2-dof) NEES: its time average in its band
    nees_c = np.mean([r.nees(["current_north", "current_east"]) for r in results], axis=0)
    lo_c, hi_c = nees_band(len(results), 2)
    assert lo_c <= np.mean(nees_c) <= hi_c


def test_covariance_stays_symmetric_positive_definite(monte_carlo: MonteCarlo) -> None:
    used = rejected = forced = 0
    for res in monte_carlo.results:
        cov = res.covariance
        np.testing.assert_array_equal(cov, np.transpose(cov, (0, 2, 1)))
        assert np.min(np.linalg.eigvalsh(cov)) > 0
        for c in res.counts.values():
            assert c["used"] + c["rejected"] == c["scheduled"] - c["lost"]
            used, rejected, forced = (
                used + c["used"],
                rejected + c["rejected"],
                forced + c["forced"],
            )
    # a consistent filter's 0.999 gate rejects about 0.1 % of the samples, and never locks out
    assert rejected / (used + rejected) < GATE_REJECTED_MAX and forced == 0


def test_constant_currents_from_every_direction(full_model: VehicleModel, zigzag: Zigzag,
                                                cruise: np.ndarray) -> None:  # fmt: skip
    for k in range(8):
        angle, speed = k * math.pi / 4, (0.1, 0.3)[k % 2]
        c = (speed * math.cos(angle), speed * math.sin(angle), 0.0)
        plant = Plant(full_model.params, current=c, dt=PLANT_DT)
        res = run_closed_loop(plant, "default", ExtendedKalmanFilter(full_model), zigzag,
                              RUN_TIME, x0=cruise, seed=300 + k)  # fmt: skip
        err = np.linalg.norm(res.current_error(), axis=1)
        assert np.max(err[res.t >= CONVERGED]) < CURRENT_TOL, (c, np.max(err[res.t >= CONVERGED]))


def test_perfect_sensors_still_estimate_the_current(full_model: VehicleModel, zigzag: Zigzag,
                                                    cruise: np.ndarray) -> None:  # fmt: skip
    for k, c in enumerate([(0.25, 0.1, 0.0), (-0.05, -0.3, 0.0)]):
        plant = Plant(full_model.params, current=c, dt=PLANT_DT)
        res = run_closed_loop(plant, "perfect", ExtendedKalmanFilter(full_model), zigzag, 20.0,
                              x0=cruise, seed=400 + k)  # fmt: skip
        err = res.error()
        assert np.max(np.abs(err[:, :12])) < PERFECT_TOL  # the states are handed over
        assert np.linalg.norm(res.current_error()[0]) > 0.25  # not known at the start
        late = res.t >= CONVERGED
        assert np.max(np.linalg.norm(res.current_error()[late], axis=1)) < CURRENT_TOL


# -- mismatched plants: the biases of the docs' table ----------------------------------
BASE = VehicleParams()
MISMATCHES: dict[str, VehicleParams] = {
    "drag +20 %": BASE.replace(cd_axial=1.2 * BASE.cd_axial, cd_crossflow=1.2 * BASE.cd_crossflow),
    "drag -20 %": BASE.replace(cd_axial=0.8 * BASE.cd_axial, cd_crossflow=0.8 * BASE.cd_crossflow),
    "lift +20 %": BASE.replace(cl_body=1.2 * BASE.cl_body),
    "lift -20 %": BASE.replace(cl_body=0.8 * BASE.cl_body),
    "gains +5 %": BASE.replace(thrust_gain=1.05),
    "gains -5 %": BASE.replace(thrust_gain=0.95),
    "gains port +5 %, starboard -5 %": BASE.replace(thrust_gain=(1.05, 0.95, 0.95, 1.05)),
}
"""The true vehicles: the controller's but for one group of numbers (drag: axial and cross-flow)."""

BIAS_CURRENTS = [(0.2, 0.0, 0.0), (0.0, 0.2, 0.0), (-0.2, 0.0, 0.0), (0.0, -0.2, 0.0)]
BIAS_FROM = 15.0  # s: the bias is the error averaged over the second half of the runs


@dataclass
class Bias:
    mean: np.ndarray  # (2,) north, east, averaged over the runs
    spread: float  # largest |bias| of one run
    sigma: float  # the filter's own standard deviation (mean of the two components)
    runs: list[ClosedLoopResult]


def measure_bias(model: VehicleModel, pilot: Autopilot, params: VehicleParams,
                 manoeuvre: str) -> Bias:  # fmt: skip
    """The current estimate's bias on a plant of ``params`` (4 runs, currents from N, E, S, W)."""
    pilot.heading = 0.0
    pilot.depth = float(pilot.trim.state[2])
    law: Any = Zigzag(pilot, math.radians(60.0), 7.5) if manoeuvre == "zig-zag" else pilot
    runs, biases, sigmas = [], [], []
    for k, c in enumerate(BIAS_CURRENTS):
        plant = Plant(params, current=c, dt=PLANT_DT)
        res = run_closed_loop(plant, "default", ExtendedKalmanFilter(model), law, RUN_TIME,
                              x0=pilot.trim.state.copy(), seed=100 + k)  # fmt: skip
        late = res.t >= BIAS_FROM
        biases.append(res.current_error()[late].mean(axis=0))
        sigmas.append(res.std()[late, 12:].mean())
        runs.append(res)
    b = np.array(biases)
    return Bias(b.mean(axis=0), float(np.max(np.linalg.norm(b, axis=1))), float(np.mean(sigmas)),
                runs)  # fmt: skip


def documented_biases() -> dict[tuple[str, str], tuple[float, float]]:
    """(plant, manoeuvre) -> (bias north, bias east) from the table of docs/estimation.md."""
    text = DOCS.read_text(encoding="utf-8")
    table = text.split("<!-- bias table -->", 2)[1]
    rows: dict[tuple[str, str], tuple[float, float]] = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 4 and re.fullmatch(r"[+-−]?\d+\.\d+", cells[2].replace("−", "-")):
            north, east = (float(c.replace("−", "-")) for c in cells[2:4])
            rows[(cells[0].replace("−", "-"), cells[1])] = (north, east)
    return rows


@pytest.mark.parametrize("manoeuvre", ["zig-zag", "straight"])
def test_mismatched_plants_biases_are_the_documented_ones(
    full_model: VehicleModel, pilot: Autopilot, manoeuvre: str
) -> None:
    table = documented_biases()
    for name, params in {"matched": BASE, **MISMATCHES}.items():
        bias = measure_bias(full_model, pilot, params, manoeuvre)
        north, east = table[(name, manoeuvre)]
        np.testing.assert_allclose(bias.mean, [north, east], rtol=0, atol=BIAS_TOL,
                                   err_msg=f"{name}, {manoeuvre}")  # fmt: skip
        if manoeuvre == "straight" and name.startswith(("drag", "gains +", "gains -")):
            # along the track (north) the drag balance gives the bias in closed form:
            # g T = k D(u_r) with D ~ u_r^2 => u_r,est = (U - c) sqrt(k / g), bias = ...
            k = 1.2 if "drag +" in name else 0.8 if "drag -" in name else 1.0
            g = 1.05 if "gains +" in name else 0.95 if "gains -" in name else 1.0
            for c, res in zip(BIAS_CURRENTS, bias.runs, strict=True):
                late = res.t >= BIAS_FROM
                ground = float(np.mean(res.truth[late, 6]))
                expected = (ground - c[0]) * (1 - math.sqrt(k / g))
                measured = float(np.mean(res.current_error()[late, 0]))
                assert abs(measured - expected) < CLOSED_FORM_TOL, (name, c, measured, expected)


# -- the run itself: reproducible, any thrust law, the law sees only the estimate -------
SHORT = 2.0  # s
THRUST = np.array([2.0, 2.0, 2.5, 2.5])


def short_run(model: VehicleModel, thrust: Any = THRUST, seed: int | None = 11,
              **kwargs: Any) -> ClosedLoopResult:  # fmt: skip
    plant = Plant(model.params, current=OceanCurrent((0.1, 0.2, 0.0), walk=0.01), dt=PLANT_DT)
    return run_closed_loop(plant, "default", ExtendedKalmanFilter(model), thrust, SHORT,
                           seed=seed, **kwargs)  # fmt: skip


def test_reproducible_from_the_seed(full_model: VehicleModel) -> None:
    a, b, c = short_run(full_model), short_run(full_model), short_run(full_model, seed=12)
    for name in ("truth", "current", "estimate", "covariance", "thrust"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.estimate, c.estimate)
    assert not np.array_equal(a.current, c.current)  # the walk too
    # the same plant and filter objects, run twice: nothing leaks from one run into the next
    plant = Plant(full_model.params, current=(0.1, 0.2, 0.0), dt=PLANT_DT)
    ekf = ExtendedKalmanFilter(full_model)
    first = run_closed_loop(plant, "default", ekf, THRUST, SHORT, seed=13)
    second = run_closed_loop(plant, "default", ekf, THRUST, SHORT, seed=13)
    np.testing.assert_array_equal(first.estimate, second.estimate)


def test_the_controller_s_model_does_not_reach_the_plant(full_model: VehicleModel) -> None:
    """Change the controller's vehicle: the plant's truth under the same thrust and seed stays."""
    other = full_model.with_params(full_model.params.replace(cd_axial=0.6, mass=30.0))
    plant = Plant(full_model.params, current=(0.1, 0.2, 0.0), dt=PLANT_DT)
    runs = [
        run_closed_loop(plant, "default", ExtendedKalmanFilter(m), THRUST, SHORT, seed=15)
        for m in (full_model, other)
    ]
    np.testing.assert_array_equal(runs[0].truth, runs[1].truth)
    np.testing.assert_array_equal(runs[0].current, runs[1].current)
    assert not np.array_equal(runs[0].estimate, runs[1].estimate)
    assert full_model.params.cd_axial != 0.6 and plant.model_.params.cd_axial != 0.6


def test_profile_and_constant_thrust_agree(full_model: VehicleModel) -> None:
    n = round(SHORT / PERIOD)
    const = short_run(full_model, THRUST)
    profile = short_run(full_model, np.tile(THRUST, (n, 1)))
    np.testing.assert_array_equal(const.estimate, profile.estimate)
    np.testing.assert_array_equal(profile.thrust, np.tile(THRUST, (n, 1)))
    assert const.t.shape == (n + 1,) and const.t[-1] == pytest.approx(SHORT, rel=1e-12)


def test_feedback_law_sees_the_estimate_not_the_truth(full_model: VehicleModel) -> None:
    seen: list[np.ndarray] = []

    def law(t: float, state: np.ndarray) -> np.ndarray:
        seen.append(state.copy())
        return THRUST + 0.1 * math.sin(t)

    res = short_run(full_model, law)
    np.testing.assert_array_equal(np.array(seen), res.estimate[:-1, :12])
    assert not np.allclose(np.array(seen), res.truth[:-1])
    np.testing.assert_allclose(res.thrust[:, 0], THRUST[0] + 0.1 * np.sin(res.t[:-1]),
                               rtol=1e-12, atol=1e-12)  # fmt: skip


def test_result_reads_back(full_model: VehicleModel) -> None:
    res = short_run(full_model)
    err = res.error()
    assert np.all(err[:, 3:6] > -np.pi) and np.all(err[:, 3:6] <= np.pi)
    k = 7
    idx = [res.state_names.index("u"), res.state_names.index("current_east")]
    e = err[k, idx]
    marginal = res.covariance[k][np.ix_(idx, idx)]
    assert res.nees(["u", "current_east"])[k] == pytest.approx(
        float(e @ np.linalg.solve(marginal, e)), rel=1e-10
    )
    assert res.nees()[k] == pytest.approx(
        float(err[k] @ np.linalg.solve(res.covariance[k], err[k])), rel=1e-10
    )
    np.testing.assert_allclose(res.std() ** 2, np.einsum("kii->ki", res.covariance), rtol=1e-12,
                               atol=0)  # fmt: skip
    truth = res.truth_trajectory()
    assert isinstance(truth, Trajectory) and len(truth) == res.t.size
    np.testing.assert_allclose(res.estimate_trajectory().state[:, 6:], res.estimate[:, 6:12],
                               rtol=0, atol=0)  # fmt: skip
    assert res.counts["position"]["scheduled"] == 3  # 0, 1 and 2 s
    assert res.meta["seed"] == 11 and res.meta["plant"]["current"]["walk"] == 0.01
    assert res.actual_thrust is None  # the plant delivers what is commanded


def test_thruster_errors_are_recorded(full_model: VehicleModel) -> None:
    plant = Plant(full_model.params, thrust_gain=1.1, thrust_max=2.2, dt=PLANT_DT)
    res = run_closed_loop(plant, "default", ExtendedKalmanFilter(full_model), THRUST, SHORT,
                          seed=14)  # fmt: skip
    assert res.actual_thrust is not None
    np.testing.assert_allclose(res.actual_thrust, np.tile(np.minimum(1.1 * THRUST, 2.2), (20, 1)),
                               rtol=1e-12, atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    ("change", "argument"),
    [
        ({"period": 0.03}, "period"),  # not a whole number of plant steps
        ({"t_final": 2.05}, "t_final"),
        ({"thrust": np.zeros((3, 4))}, "thrust"),
        ({"thrust": [1.0, 2.0]}, "thrust"),
        ({"thrust": lambda t, s: [1.0]}, "thrust"),
        ({"plant": "the sea"}, "plant"),
        ({"estimator": None}, "estimator"),
        ({"sensors": 5}, "sensors"),
        ({"seed": -3}, "seed"),
    ],
)
def test_bad_arguments_are_named(full_model: VehicleModel, change: dict[str, Any],
                                 argument: str) -> None:  # fmt: skip
    args: dict[str, Any] = {
        "plant": Plant(full_model.params, dt=PLANT_DT), "sensors": "default",
        "estimator": ExtendedKalmanFilter(full_model), "thrust": THRUST, "t_final": SHORT,
    }  # fmt: skip
    kwargs: dict[str, Any] = {"period": PERIOD, "seed": 1}
    for key, value in change.items():
        (args if key in args else kwargs)[key] = value
    with pytest.raises(InputError) as err:
        run_closed_loop(**args, **kwargs)
    assert err.value.argument == argument


def test_a_plant_that_blows_up_says_when(full_model: VehicleModel) -> None:
    plant = Plant(full_model.params, dt=PLANT_DT, disturbance=(1e200,) * 6)
    with pytest.raises(NonFiniteStateError):
        run_closed_loop(plant, "default", ExtendedKalmanFilter(full_model), THRUST, SHORT, seed=1)
