"""The figures docs/identification.md states, computed from the runs the page describes.

The recovery table of the six coefficients, the correlations the report gives for the
pairs a run separates only a little, the paper's case 2 (the best baseline of the
designs) and what its channels tell of the yaw added mass, the fit's KKT band and the
default noise: each asserted to the digits the page prints (a number printed to d
decimals lies within half a unit of its last digit of the computed one).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import VehicleModel, build_model
from uv_casadi.closedloop import Plant
from uv_casadi.identification import DEFAULT_NOISE, Experiment, identify, record_experiment

from .conftest import SIX, SURGE_THRUST, manoeuvre, true_vehicle

SURGE = ["hydrodynamics.cd_axial", "hydrodynamics.added_mass[0]"]
FOUR = [*SURGE, "hydrodynamics.added_mass[5]", "hydrodynamics.cd_crossflow"]


def close(value: float, printed: float, decimals: int) -> bool:
    return abs(value - printed) <= 0.5 * 10.0**-decimals


# the page's recovery table: truth, fitted, std error (each with its decimals), z
RECOVERY = [
    ((0.3900, 4), (0.3895, 4), (0.00043, 5), -1.2),
    ((1.6295, 4), (1.6260, 4), (0.10, 2), -0.0),
    ((17.7196, 4), (17.7232, 4), (0.036, 3), +0.1),
    ((1.8892, 4), (1.8754, 4), (0.014, 3), -1.0),
    ((0.7700, 4), (0.7710, 4), (0.0042, 4), +0.2),
    ((0.8400, 4), (0.8407, 4), (0.0023, 4), +0.3),
]


def test_recovery_table(full_model: VehicleModel, manoeuvring_runs: list[Experiment]) -> None:
    """Two 30 s autopilot runs of a vehicle 20-50 % off the defaults: the page's table."""
    fit = identify(full_model, manoeuvring_runs, SIX)
    assert fit.converged and fit.iterations == 5, (fit.converged, fit.iterations)
    truth = true_vehicle().to_vector()[full_model.parametric.layout.indices(SIX)]
    z = (fit.estimates - truth) / fit.standard_errors
    rows = zip(truth, fit.estimates, fit.standard_errors, z, RECOVERY, strict=True)
    for t, e, s, zz, (pt, pe, ps, pz) in rows:
        assert close(t, *pt) and close(e, *pe) and close(s, *ps), (t, e, s)
        assert close(zz, pz, 1), (zz, pz)
    assert close(fit.chi2_reduced, 1.031, 3), fit.chi2_reduced


def test_current_along_the_track_against_the_axial_drag(full_model: VehicleModel) -> None:
    """A 20 s straight run in a 0.1 m/s current: the pair at +0.997, reported as correlated."""
    plant = Plant(true_vehicle(), disturbance=[0.0] * 6, current=(0.1, 0.0, 0.0))
    run, _ = record_experiment(plant, SURGE_THRUST, 20.0, seed=3, name="straight")
    guess = build_model(true_vehicle().replace(cd_axial=0.3), terms="full")
    fit = identify(guess, [run], ["hydrodynamics.cd_axial", "current"])
    ((a, b, rho),) = fit.report.correlated
    assert (a, b) == ("hydrodynamics.cd_axial", "current north (straight)")
    assert close(rho, 0.997, 3), rho
    assert (
        "hydrodynamics.cd_axial and current north (straight) are strongly correlated"
        " (correlation +0.997)" in fit.report.lines()[0]
    )


def test_crossflow_drag_lift_and_its_centre_at_small_angles(full_model: VehicleModel) -> None:
    """5 deg heading steps (sway and heave below 3 cm/s): the lift, linear in the angle,
    dominates the quadratic cross-flow drag: correlation -0.81, the drag to +-13 %, the
    lift to +-1.3 %; the lift against its centre of pressure +0.83."""
    plant = Plant(true_vehicle(), disturbance=[0.0] * 6)
    run, truth = record_experiment(plant, manoeuvre(full_model, 1.0, 5.0, 0.2), 30.0, seed=2)
    assert np.abs(truth[:, 7:9]).max() < 0.03
    guess = build_model(
        true_vehicle().replace(cd_crossflow=1.1, cl_body=1.2, x_body_lift=-0.18), terms="full"
    )
    fit = identify(guess, [run], ["hydrodynamics.cd_crossflow", "hydrodynamics.cl_body"])
    assert close(fit.correlation[0, 1], -0.81, 2), fit.correlation
    relative = fit.standard_errors / np.abs(fit.estimates)
    assert close(relative[0], 0.13, 2) and close(relative[1], 0.013, 3), relative
    lift = identify(guess, [run], ["hydrodynamics.cl_body", "hydrodynamics.x_body_lift"])
    assert close(lift.correlation[0, 1], 0.83, 2), lift.correlation


def test_case_two_is_a_spiral_whose_roll_and_pitch_tell_the_yaw_added_mass(
    full_model: VehicleModel,
) -> None:
    """The paper's case 2 scaled into 20 N and flown open loop for 20 s (cut at +-3 m of
    depth): the best baseline of the designs.  It spirals at up to 2.55 m/s, 1.28 rad/s of
    yaw rate and 47 deg of pitch, p r and q r at RMS 0.855 and 0.699 (rad/s)^2; its
    expected standard errors of the axial drag and the surge added mass are 0.00059 and
    0.011; without the roll and pitch channels (phi, theta, p, q) that of the yaw added
    mass is 4.9 times as large, without heading and yaw rate 1.1 times: the yaw added mass
    is told by the added-mass Coriolis terms in q r and p r."""
    from uv_casadi.identification import expected_information
    from uv_casadi.identification.design import (
        _errors,
        _predict,
        _run_experiment,
        _within_depth,
        baseline_information,
    )
    from uv_casadi.simulation.runner import PAPER_CASES

    base = baseline_information(full_model, SURGE, 20.0, thrust_max=20.0, depth_bounds=(-3, 3))
    best = min(base, key=lambda case: float(base[case][0]))
    assert best == "case2" and all(np.all(base["case2"] <= b) for b in base.values())
    assert close(base["case2"][0], 0.00059, 5) and close(base["case2"][1], 0.011, 3), base

    thrust = np.array(PAPER_CASES["case2"], dtype=float)
    thrust *= 20.0 / thrust.max()
    states, commanded = _predict(full_model, lambda t, x: thrust, 20.0, 0.1)
    n = _within_depth(states, commanded.shape[0], (-3.0, 3.0))
    states = states[: n + 1]
    assert close(np.linalg.norm(states[:, 6:9], axis=1).max(), 2.55, 2)
    assert close(np.abs(states[:, 11]).max(), 1.28, 2)
    assert close(math.degrees(np.abs(states[:, 4]).max()), 47, 0)
    # the factors of the added-mass Coriolis terms in which the yaw added mass enters the
    # pitch (p r) and roll (q r) equations, RMS over the run, (rad/s)^2
    assert close(np.sqrt(np.mean((states[:, 9] * states[:, 11]) ** 2)), 0.855, 3)
    assert close(np.sqrt(np.mean((states[:, 10] * states[:, 11]) ** 2)), 0.699, 3)

    def errors(dropped: tuple[str, ...]) -> np.ndarray:
        noise = {c: v for c, v in DEFAULT_NOISE.items() if c not in dropped}
        run = _run_experiment(states, commanded[:n], 0.1, noise)
        return _errors(*expected_information(full_model, [run], FOUR))

    every = errors(())
    assert np.allclose(every, baseline_information(full_model, FOUR, 20.0, thrust_max=20.0,
                                                   depth_bounds=(-3, 3))["case2"])  # fmt: skip
    yaw = FOUR.index("hydrodynamics.added_mass[5]")
    assert close(errors(("phi", "theta", "p", "q"))[yaw] / every[yaw], 4.9, 1)
    assert close(errors(("psi", "r"))[yaw] / every[yaw], 1.1, 1)


def test_the_kkt_band_has_half_width_23(
    full_model: VehicleModel,
    monkeypatch: pytest.MonkeyPatch,
    surge_truth: tuple[np.ndarray, np.ndarray],
) -> None:
    """Node by node, 12 states then the 12 multipliers of the node's continuity defect: a
    multiplier row reaches its own node's states and the next node's, 23 places either side."""
    from uv_casadi.identification import problem

    from .conftest import noisy

    widths: list[tuple[int, int]] = []

    class Recorded(problem.BandedKKT):
        def __init__(self, *args: object, **kwargs: object) -> None:
            super().__init__(*args, **kwargs)  # type: ignore[arg-type]
            widths.append((self.kl, self.ku))

    monkeypatch.setattr(problem, "BandedKKT", Recorded)
    time, truth = surge_truth
    run = noisy(time, truth, np.random.default_rng(1), {"u": 0.01, "x": 0.05, "z": 0.02})
    fit = identify(full_model, [run], SURGE)
    assert fit.converged and widths
    assert set(widths) == {(23, 23)}


def test_default_noise_is_the_default_suites_as_the_page_lists_it() -> None:
    """USBL 1 m, depth 0.02 m, roll and pitch 0.2 deg, heading 1 deg, DVL 0.01 m/s, gyro
    0.2 deg/s (`channel_noise` of the default suite is this, test_experiment.py)."""
    deg = math.radians(1.0)
    attitude, rate = {"phi": 0.2 * deg, "theta": 0.2 * deg, "psi": deg}, 0.2 * deg
    stated = {"x": 1.0, "y": 1.0, "z": 0.02, **attitude, "u": 0.01, "v": 0.01, "w": 0.01}
    stated |= {"p": rate, "q": rate, "r": rate}
    assert set(DEFAULT_NOISE) == set(stated)
    for channel, value in stated.items():
        assert math.isclose(DEFAULT_NOISE[channel], value, rel_tol=1e-12), channel
