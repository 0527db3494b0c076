"""identify(): recovery of known numbers, calibrated standard errors, identifiability in words."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import VehicleModel
from uv_casadi.errors import InputError
from uv_casadi.identification import DEFAULT_NOISE, Experiment, identify

from .conftest import SIX, SURGE_THRUST, noisy, true_vehicle


def _truth_of(names: list[str]) -> np.ndarray:
    from uv_casadi.model.vector import parameter_layout

    p = true_vehicle().to_vector()
    return p[parameter_layout(4).indices(names)]


def test_recovers_six_coefficients_within_three_standard_errors(
    full_model: VehicleModel, manoeuvring_runs: list[Experiment]
) -> None:
    fit = identify(full_model, manoeuvring_runs, SIX)
    assert fit.converged, fit.message
    truth = _truth_of(SIX)
    initial = full_model.p[full_model.parametric.layout.indices(SIX)]
    # the truth is 20-50 % off the first guess, and the fit lands within 3 sigma of it
    assert np.all(np.abs(truth / initial - 1) >= 0.19)
    z = (fit.estimates - truth) / fit.standard_errors
    assert np.all(np.abs(z) < 3.0), dict(zip(SIX, z, strict=True))
    assert fit.report.identifiable
    # the residuals are the noise: chi^2 per degree of freedom near 1, each channel near 1
    assert 0.9 < fit.chi2_reduced < 1.1
    for c, v in fit.normalised_rms.items():
        assert 0.8 < v < 1.2, (c, v)
    # the fitted vehicle carries the estimates
    assert fit.params.cd_axial == pytest.approx(fit.estimate("hydrodynamics.cd_axial")[0])
    assert np.all(np.abs(fit.correlation) <= 1 + 1e-9)
    # continuity closed: the fitted run is one trajectory of the model, within the noise
    run = manoeuvring_runs[0]
    assert fit.fitted[0].shape == (run.n_samples, 12)
    assert fit.rms["u"] < 1.3 * DEFAULT_NOISE["u"]
    assert set(fit.residuals[0]) == set(run.channels)


@pytest.mark.slow
def test_standard_errors_agree_with_monte_carlo(
    full_model: VehicleModel, surge_truth: tuple[np.ndarray, np.ndarray]
) -> None:
    """200 seeded noise draws on one surge run: coverage of 2-sigma intervals and SE vs spread."""
    time, truth = surge_truth
    names = ["hydrodynamics.cd_axial", "hydrodynamics.added_mass[0]"]
    target = _truth_of(names)
    noise = {"u": 0.02, "x": 0.05, "z": 0.02, "theta": 0.005, "q": 0.005, "w": 0.02}
    rng = np.random.default_rng(2026)
    est, se = [], []
    for _ in range(200):
        fit = identify(full_model, [noisy(time, truth, rng, noise)], names)
        assert fit.converged
        est.append(fit.estimates)
        se.append(fit.standard_errors)
    est_a, se_a = np.array(est), np.array(se)
    covered = np.abs(est_a - target) <= 2 * se_a
    coverage = covered.mean(axis=0)
    assert np.all((coverage >= 0.90) & (coverage <= 0.99)), coverage
    spread = est_a.std(axis=0, ddof=1)
    ratio = se_a.mean(axis=0) / spread
    assert np.all(np.abs(ratio - 1) < 0.2), ratio
    # unbiased: the mean of 200 draws within a quarter of the spread (3.5 of its own errors)
    bias = est_a.mean(axis=0) - target
    assert np.all(np.abs(bias) < 0.25 * spread), bias / spread


def test_gain_surge_added_mass_and_drag_in_surge_runs(
    full_model: VehicleModel, surge_truth: tuple[np.ndarray, np.ndarray]
) -> None:
    """All four gains scale the thrust as the mass and the drag scale the hull's answer."""
    time, truth = surge_truth
    run = noisy(time, truth, np.random.default_rng(3), {"u": 0.01, "x": 0.05})
    names = ["thrusters.gain", "hydrodynamics.added_mass[0]", "hydrodynamics.cd_axial"]
    fit = identify(full_model, [run], names, max_iter=10)
    assert not fit.report.identifiable
    # one combination names a gain with the surge added mass and the axial drag, in words
    both = [
        c for c in fit.report.unidentifiable
        if {"hydrodynamics.added_mass[0]", "hydrodynamics.cd_axial"} <= set(c.names)
        and any(n.startswith("thrusters.gain") for n in c.names)
    ]  # fmt: skip
    assert both and "cannot separate" in both[0].text
    # the four gains apart: the run has no yaw or pitch moment to tell them from each other
    assert any(
        all(n.startswith("thrusters.gain") for n in c.names) and len(c.names) >= 2
        for c in fit.report.unidentifiable
    )
    # not fitted: every number named is held at its first guess, its standard error infinite
    assert np.allclose(fit.estimates, fit.initial)
    assert np.all(np.isinf(fit.standard_errors))


def test_lift_from_runs_without_angle_of_attack(
    full_model: VehicleModel, surge_truth: tuple[np.ndarray, np.ndarray]
) -> None:
    time, truth = surge_truth
    sensed = {"u": 0.01, "x": 0.05, "w": 0.01, "z": 0.02, "theta": 0.0035, "q": 0.0035}
    run = noisy(time, truth, np.random.default_rng(4), sensed)
    from uv_casadi import build_model

    # the rest of the vehicle known: the first guess is the truth with the default drag and lift
    guess = build_model(true_vehicle().replace(cd_axial=0.3, cl_body=1.2), terms="full")
    fit = identify(guess, [run], ["hydrodynamics.cd_axial", "hydrodynamics.cl_body"])
    combos = fit.report.unidentifiable
    assert [c.names for c in combos] == [("hydrodynamics.cl_body",)]
    assert "not identifiable" in combos[0].text
    cd, cd_se = fit.estimate("hydrodynamics.cd_axial")
    assert np.isfinite(cd_se) and abs(cd - 0.39) < 3 * cd_se
    assert fit.estimate("hydrodynamics.cl_body") == (pytest.approx(1.2, rel=1e-12), np.inf)


def test_current_per_experiment_is_estimated(full_model: VehicleModel) -> None:
    from uv_casadi import build_model
    from uv_casadi.closedloop import Plant
    from uv_casadi.identification import record_experiment

    from .conftest import manoeuvre

    plant = Plant(true_vehicle(), disturbance=[0.0] * 6, current=(0.15, -0.1, 0.0))
    run, _ = record_experiment(plant, manoeuvre(full_model, 1.0, 30.0, 1.0), 20.0, seed=5)
    # the other numbers known: the first guess is the true vehicle with the default axial drag
    guess = build_model(true_vehicle().replace(cd_axial=0.3), terms="full")
    fit = identify(guess, [run], ["hydrodynamics.cd_axial", "current"])
    assert fit.converged and fit.report.identifiable
    assert abs(fit.estimates[0] - 0.39) < 3 * fit.standard_errors[0]
    (c,), (c_se,) = fit.currents, fit.current_errors
    assert c is not None and c_se is not None
    assert np.all(np.abs(c[:2] - [0.15, -0.1]) < 3 * c_se[:2] + 1e-3)


def test_bounds_hold(full_model: VehicleModel, surge_truth: tuple[np.ndarray, np.ndarray]) -> None:
    time, truth = surge_truth
    run = noisy(time, truth, np.random.default_rng(6), {"u": 0.01, "x": 0.05})
    fit = identify(
        full_model,
        [run],
        ["hydrodynamics.cd_axial"],
        bounds={"hydrodynamics.cd_axial": (0.0, 0.35)},
    )
    assert fit.estimates[0] == pytest.approx(0.35)  # the truth, 0.39, is outside


@pytest.mark.parametrize(
    ("estimate", "match"),
    [
        ([], "non-empty"),
        (["hydrodynamics.nope"], "must be one of"),
        (["thrusters.time_constant"], "structure"),
        (["hydrodynamics.cd_axial", "hydrodynamics.cd_axial"], "twice"),
    ],
)
def test_bad_estimate_names(
    full_model: VehicleModel,
    surge_truth: tuple[np.ndarray, np.ndarray],
    estimate: list[str],
    match: str,
) -> None:
    time, truth = surge_truth
    run = noisy(time, truth, np.random.default_rng(0), {"u": 0.01})
    with pytest.raises(InputError, match=match):
        identify(full_model, [run], estimate)


def test_experiments_of_different_rates_refused(full_model: VehicleModel) -> None:
    a = Experiment(
        time=np.arange(11) * 0.1, thrust=np.ones((10, 4)), measurements={"u": np.zeros(11)}
    )
    b = Experiment(
        time=np.arange(11) * 0.2, thrust=np.ones((10, 4)), measurements={"u": np.zeros(11)}
    )
    with pytest.raises(InputError, match="sample interval"):
        identify(full_model, [a, b], ["hydrodynamics.cd_axial"])
    assert SURGE_THRUST[2] > SURGE_THRUST[0]


def test_current_against_drag_in_a_straight_run(full_model: VehicleModel) -> None:
    """At constant speed, a current along the track trades against the axial drag."""
    from uv_casadi import build_model
    from uv_casadi.closedloop import Plant
    from uv_casadi.identification import record_experiment

    plant = Plant(true_vehicle(), disturbance=[0.0] * 6, current=(0.1, 0.0, 0.0))
    run, _ = record_experiment(plant, SURGE_THRUST, 20.0, seed=3, name="straight")
    guess = build_model(true_vehicle().replace(cd_axial=0.3), terms="full")
    fit = identify(guess, [run], ["hydrodynamics.cd_axial", "current"])
    pairs = {(a, b): rho for a, b, rho in fit.report.correlated}
    rho = pairs[("hydrodynamics.cd_axial", "current north (straight)")]
    assert rho > 0.95
    assert any("strongly correlated" in line for line in fit.report.lines())


def test_small_angles_leave_the_crossflow_drag_to_the_lift(full_model: VehicleModel) -> None:
    """At a few degrees of drift the body lift (linear) dominates the cross-flow drag
    (quadratic): the two are correlated and the drag is determined far worse; the lift and its
    centre of pressure are correlated too."""
    from uv_casadi import build_model
    from uv_casadi.closedloop import Plant
    from uv_casadi.identification import record_experiment

    from .conftest import manoeuvre

    plant = Plant(true_vehicle(), disturbance=[0.0] * 6)
    run, truth = record_experiment(plant, manoeuvre(full_model, 1.0, 5.0, 0.2), 30.0, seed=2)
    assert np.abs(truth[:, 7:9]).max() < 0.05  # sway and heave below 5 cm/s
    guess = build_model(
        true_vehicle().replace(cd_crossflow=1.1, cl_body=1.2, x_body_lift=-0.18), terms="full"
    )
    fit = identify(guess, [run], ["hydrodynamics.cd_crossflow", "hydrodynamics.cl_body"])
    rel = fit.standard_errors / np.abs(fit.estimates)
    assert fit.correlation[0, 1] < -0.7 and rel[0] > 5 * rel[1]
    lift = identify(guess, [run], ["hydrodynamics.cl_body", "hydrodynamics.x_body_lift"])
    assert lift.correlation[0, 1] > 0.7


MASS_PAIR = ["rigid_body.mass", "hydrodynamics.added_mass[0]"]
HEAVE_TOO = {"u": 0.02, "x": 0.05, "z": 0.02, "theta": 0.005, "q": 0.005, "w": 0.02}


def test_mass_and_surge_added_mass_in_surge_runs(
    full_model: VehicleModel, surge_truth: tuple[np.ndarray, np.ndarray]
) -> None:
    """In surge the mass and the surge added mass enter as m - X_udot; the mass is also the
    weight W = m g, while the buoyancy B is a number of its own.

    The information at the truth (a noise-free surge run: no heave, no pitch): measured in
    surge alone, the pair is one inseparable combination; with the depth, heave and pitch
    measured, a heavier hull would sink, so the weight separates them; with the buoyancy
    estimated too, W - B is free again and the three make one combination (mass and
    buoyancy together, the added mass against the mass).  On noisy surge channels the fit
    reports the pair and holds it; with the heave measured it recovers both within 3
    standard errors.
    """
    from uv_casadi import build_model
    from uv_casadi.identification import expected_information
    from uv_casadi.identification.design import _predict, _run_experiment
    from uv_casadi.identification.fit import analyse

    truth_params = true_vehicle()
    truth_model = build_model(truth_params, terms="full")
    states, thrust = _predict(truth_model, lambda t, x: np.array(SURGE_THRUST), 10.0, 0.1)
    assert np.abs(states[:, [2, 4, 8, 10]]).max() < 1e-9  # a pure surge run

    def report(noise: dict[str, float], names: list[str]) -> list[tuple[str, ...]]:
        info, _ = expected_information(truth_model, [_run_experiment(states, thrust, 0.1, noise)],
                                       names)  # fmt: skip
        return [tuple(sorted(c.names)) for c in analyse(info, names, 0.5)[0].unidentifiable]

    assert report({"u": 0.01, "x": 0.05}, MASS_PAIR) == [tuple(sorted(MASS_PAIR))]
    assert report(HEAVE_TOO, MASS_PAIR) == []
    three = [*MASS_PAIR, "hydrostatics.buoyancy"]
    assert report(HEAVE_TOO, three) == [tuple(sorted(three))]

    time, truth = surge_truth
    default_a0 = full_model.params.added_mass_diagonal[0]
    added = truth_params.added_mass_diagonal.copy()
    added[0] = default_a0
    # noisy surge channels alone, the rest of the vehicle known: reported, not fitted (the
    # free heave and pitch would lend the pair information the data do not have, through
    # the Munk moment, were the direction not held for having none at the first guess)
    level = build_model(truth_params.replace(added_mass=tuple(added)), terms="full")
    for seed in (5, 6):
        surge = noisy(time, truth, np.random.default_rng(seed), {"u": 0.01, "x": 0.05})
        fit = identify(level, [surge], MASS_PAIR)
        assert [tuple(sorted(c.names)) for c in fit.report.unidentifiable] == [
            tuple(sorted(MASS_PAIR))
        ]
        assert np.allclose(fit.estimates, fit.initial) and np.all(np.isinf(fit.standard_errors))
    run = noisy(time, truth, np.random.default_rng(6), HEAVE_TOO)
    guess = build_model(
        truth_params.replace(mass=1.2 * truth_params.mass, buoyancy=truth_params.buoyancy_force,
                             added_mass=tuple(added)),
        terms="full",
    )  # fmt: skip
    fit = identify(guess, [run], MASS_PAIR)
    assert fit.converged and fit.report.identifiable
    z = (fit.estimates - [truth_params.mass, truth_params.added_mass_diagonal[0]]) / (
        fit.standard_errors
    )
    assert np.all(np.abs(z) < 3.0), z
