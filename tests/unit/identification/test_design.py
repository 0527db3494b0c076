"""design_experiment(): a closed-loop manoeuvre that beats the paper's constant-thrust cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uv_casadi import VehicleModel
from uv_casadi.errors import InputError
from uv_casadi.identification import design_experiment, expected_information, identify

SURGE = ["hydrodynamics.cd_axial", "hydrodynamics.added_mass[0]"]


@pytest.mark.slow
def test_design_halves_the_standard_errors_of_the_best_paper_case(full_model: VehicleModel) -> None:
    design = design_experiment(
        full_model, SURGE, 20.0, segments=4, max_heading=math.radians(90), max_evaluations=40
    )
    assert set(design.baseline_errors) == {"case1", "case2", "case3"}
    # the same duration and bounds: 20 s, |thrust| <= 20 N, depth within +-3 m
    run = design.experiment
    assert run.time[-1] == pytest.approx(20.0)
    assert np.all(np.abs(run.thrust) <= 20.0 + 1e-9)
    assert np.all((run.measurements["z"] >= -3.5) & (run.measurements["z"] <= 3.5))
    assert np.all(design.improvement() >= 2.0), design.improvement()
    # the expected errors are those a fit of the designed run reports
    fit = identify(full_model, [run], SURGE)
    assert np.allclose(fit.standard_errors, design.standard_errors, rtol=0.05)


def test_expected_information_is_what_the_fit_reports(full_model: VehicleModel) -> None:
    """On a noise-free prediction, the design's information equals the fit's at the truth."""
    from uv_casadi.identification.design import _predict, _run_experiment

    states, thrust = _predict(full_model, lambda t, x: np.array([5.0, 6.0, 6.0, 5.0]), 8.0, 0.1)
    noise = {"u": 0.01, "r": 0.003, "psi": 0.01, "x": 0.5, "y": 0.5}
    run = _run_experiment(states, thrust, 0.1, noise)
    info, scale = expected_information(full_model, [run], SURGE)
    se = np.sqrt(np.diag(np.linalg.inv(info))) * scale
    fit = identify(full_model, [run], SURGE)
    assert np.allclose(
        fit.estimates, full_model.p[full_model.parametric.layout.indices(SURGE)], rtol=1e-3
    )
    assert np.allclose(fit.standard_errors, se, rtol=1e-3)


def test_bad_arguments(full_model: VehicleModel) -> None:
    with pytest.raises(InputError, match="depth_bounds"):
        design_experiment(full_model, SURGE, 10.0, depth_bounds=(1.0, -1.0))
    with pytest.raises(InputError, match="criterion"):
        design_experiment(full_model, SURGE, 10.0, criterion="A")


FOUR = [*SURGE, "hydrodynamics.added_mass[5]", "hydrodynamics.cd_crossflow"]
LOOSE_ATTITUDE = {"theta": 1.0, "q": 2.0, "psi": 1.0, "r": 2.0}


@pytest.mark.slow
def test_design_halves_the_standard_errors_of_four_numbers(full_model: VehicleModel) -> None:
    """Four numbers, the yaw added mass among them: every standard error at least halved.

    The yaw added mass enters the roll and pitch equations through the added-mass
    Coriolis terms in q r and p r, so it needs the vehicle to roll or pitch as it turns,
    as case 2's open-loop spiral does (test_page_numbers.py).  With the default attitude
    weights the D-optimal design does so far less and determines the yaw added mass
    worse than case 2 (the next test); with looser attitude weights, a faster
    cruise and the criterion on the smallest improvement, every number is determined at
    least three times as well, by a run that pitches past 70 deg and turns at over
    0.6 rad/s at over 2.4 m/s, rolling as it turns (RMS of p r above 0.4 (rad/s)^2).
    """
    design = design_experiment(
        full_model, FOUR, 20.0, segments=8, speeds=(0.5, 2.5), max_heading=math.radians(180),
        max_evaluations=400, criterion="dominate", autopilot_weights=LOOSE_ATTITUDE,
    )  # fmt: skip
    run = design.experiment
    assert run.time[-1] == pytest.approx(20.0)
    assert np.all(np.abs(run.thrust) <= 20.0 + 1e-9)
    # the depth penalty is soft (1 per 0.1 m past a bound): a few centimetres at most
    assert np.all((run.measurements["z"] >= -3.05) & (run.measurements["z"] <= 3.05))
    assert np.all(design.improvement() >= 3.0), design.improvement()
    # it pitches and turns at once, at the fast autopilot's cruise
    m = run.measurements
    assert np.degrees(np.abs(m["theta"]).max()) > 70.0, np.degrees(np.abs(m["theta"]).max())
    assert np.abs(m["r"]).max() > 0.6, np.abs(m["r"]).max()
    assert np.sqrt(m["u"] ** 2 + m["v"] ** 2 + m["w"] ** 2).max() > 2.4
    assert np.sqrt(np.mean((m["p"] * m["r"]) ** 2)) > 0.4  # rolls as it turns


@pytest.mark.slow
def test_default_attitude_weights_leave_the_yaw_added_mass_to_case_two(
    full_model: VehicleModel,
) -> None:
    """The four numbers by the D-optimal design at the default autopilot weights (6 segments,
    120 evaluations): the surge numbers and the cross-flow drag at least twice as well as
    with the best paper case, the yaw added mass worse than with case 2.  The run cruises
    at 1.5 m/s at most, and rolls and pitches while it turns far less than case 2's spiral
    (the RMS of p r and q r, the factors of the added-mass Coriolis terms in which the yaw
    added mass enters the pitch and roll equations: 0.85 and 0.70 (rad/s)^2 for case 2,
    test_page_numbers.py)."""
    design = design_experiment(
        full_model, FOUR, 20.0, segments=6, max_heading=math.radians(90), max_evaluations=120
    )
    ratio = design.improvement()
    yaw = FOUR.index("hydrodynamics.added_mass[5]")
    assert np.all(np.delete(ratio, yaw) >= 2.0) and ratio[yaw] < 1.0, ratio
    m = design.experiment.measurements
    assert np.sqrt(m["u"] ** 2 + m["v"] ** 2 + m["w"] ** 2).max() < 1.55
    assert np.sqrt(np.mean((m["p"] * m["r"]) ** 2)) < 0.3
    assert np.sqrt(np.mean((m["q"] * m["r"]) ** 2)) < 0.3
