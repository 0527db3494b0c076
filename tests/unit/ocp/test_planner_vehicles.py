"""The vehicle's numbers as NLP parameters: a re-solve for another vehicle is a planner for it.

One planner per structure: re-solved with another vehicle's ``p`` (or another
current) it gives the plan of a planner built for that vehicle, without a
build, cold or warm, within that vehicle's thrust bounds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uv_casadi import InputError, VehicleModel, VehicleParams, build_model
from uv_casadi.ocp import PLANNERS, InfeasibleRequestError, Planner, plan, planner_for
from uv_casadi.ocp import planner as planner_module

from .ocp_checks import TARGET, D, kkt_error

COST_RTOL = 1e-9
"""Relative: a re-solve's cost against the planner built for the vehicle."""

STATE_ATOL = 1e-8
"""m, rad, m/s, rad/s: a re-solve's states against the planner built for the vehicle."""

SHORT: dict[str, Any] = {"intervals": 30, "t_final": 20.0, "substeps": 2}
REFERENCE: dict[str, Any] = {"intervals": 100, "t_final": 20.0, "substeps": 1}


def vehicle_b(a: VehicleParams) -> VehicleParams:
    """Vehicle A with drag +20 %, added mass -10 %, thruster 1 at gain 1.05, in a current."""
    return a.replace(
        cd_axial=1.2 * a.cd_axial,
        cd_crossflow=1.2 * a.cd_crossflow,
        added_mass=tuple(0.9 * a.added_mass_diagonal),
        thrust_gain=(1.05, 1.0, 1.0, 1.0),
        current=(0.2, -0.1, 0.0),
    )


def assert_same_plan(result: Any, reference: Any) -> None:
    assert result.success and reference.success, (result.message, reference.message)
    assert result.cost == pytest.approx(reference.cost, rel=COST_RTOL, abs=0.0)
    np.testing.assert_allclose(result.trajectory.state, reference.trajectory.state,
                               rtol=0.0, atol=STATE_ATOL)  # fmt: skip


class NoBuild:
    """Stands in for the NLP's builders: any build fails the test."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        raise AssertionError("an NLP was built on a re-solve")


@pytest.fixture(scope="module")
def planners(full: VehicleModel) -> dict[str, Any]:
    """A planner for the full model's vehicle A, one built for vehicle B, and A's plan."""
    b_model = build_model(vehicle_b(full.params), terms="full")
    for_a, for_b = Planner(full, **SHORT), Planner(b_model, **SHORT)
    for_b.build()
    return {"a": for_a, "b": for_b, "b_model": b_model, "plan_a": for_a.solve(TARGET)}


def test_a_re_solve_for_another_vehicle_is_the_plan_of_its_own_planner(
    planners: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Drag, added mass, a thruster gain and the current as numbers of a solve: the same
    plan (cost, states) as the planner built for vehicle B, from its VehicleParams or its
    vector p, and no NLP is built for it."""
    for_a, for_b, b_model = planners["a"], planners["b"], planners["b_model"]
    solver, transcription = for_a.nlp_solver, for_a.transcription
    monkeypatch.setattr(planner_module, "Transcription", NoBuild)
    monkeypatch.setattr(planner_module, "NlpSolvers", NoBuild)
    by_b = for_b.solve(TARGET)
    by_params = for_a.solve(TARGET, params=b_model.params)
    by_vector = for_a.solve(TARGET, params=b_model.p)
    assert_same_plan(by_params, by_b)
    assert_same_plan(by_vector, by_b)
    assert by_b.cost > 5 * planners["plan_a"].cost  # B is another vehicle: holding in a current
    assert for_a.nlp_solver is solver and for_a.transcription is transcription
    # the plan says which vehicle it is for, and re-simulates as that vehicle
    assert by_params.trajectory.meta["params"]["current"] == [0.2, -0.1, 0.0]
    assert by_vector.solution is not None
    np.testing.assert_array_equal(by_vector.solution.parameters[-b_model.p.size :], b_model.p)
    assert for_a.plan_model(by_vector).params.current == (0.2, -0.1, 0.0)
    np.testing.assert_allclose(for_a.resimulation_error(by_vector),
                               for_b.resimulation_error(by_b), rtol=1e-9, atol=1e-12)  # fmt: skip
    # and back to A's own numbers: A's plan again
    assert_same_plan(for_a.solve(TARGET), planners["plan_a"])


def test_a_warm_re_solve_for_another_vehicle(planners: dict[str, Any]) -> None:
    """From A's plan: the warm re-solve for B is that of B's own planner from the same plan
    (the Newton corrector first, the warm-started solver when it gives up, reported), a KKT
    point of B's NLP.  A current of 0.2 m/s is a large change: from A's plan the warm solve
    may find another local optimum than B's cold solve (it keeps A's heading profile).  A
    small change of the current is finished by the Newton corrector, on the cold optimum
    (of the cold re-solve, which is the own planner's: the test above)."""
    for_a, for_b, b_model = planners["a"], planners["b"], planners["b_model"]
    plan_a = planners["plan_a"]
    warm = for_a.solve(TARGET, warm_start=plan_a, params=b_model.params)
    reference = for_b.solve(TARGET, warm_start=plan_a)
    assert_same_plan(warm, reference)
    assert warm.method == reference.method and warm.method in ("newton", "ipopt")
    assert warm.trajectory.meta["solver"]["method"] == warm.method
    assert (warm.method == "newton") == ("Newton corrector converged" in warm.message)
    params = np.r_[np.zeros(12), for_a.request(TARGET).target, b_model.p]
    # IPOPT's tolerance (1e-8) scales with the multipliers, which grow with the cost
    assert kkt_error(for_a, warm, params) < 1e-8 * max(1.0, warm.cost)
    # a small change: the current an estimator might report, 2 cm/s
    current = (0.02, -0.01, 0.0)
    nearby = for_a.solve(TARGET, warm_start=plan_a, current=current)
    cold = for_a.solve(TARGET, current=current)
    assert nearby.method == "newton", nearby.message
    assert nearby.trajectory.meta["params"]["current"] == list(current)
    assert_same_plan(nearby, cold)


def test_the_thrust_bounds_are_those_of_the_solves_vehicle(restoring: VehicleModel) -> None:
    """A planner for the unlimited vehicle re-solved for one whose thrusters give 3.5 N: the
    plan keeps within 3.5 N (and rides it), as its own planner's; a warm re-solve from the
    unlimited plan too; 2 N cannot reach the target in 12 s, refused before solving."""
    opts: dict[str, Any] = {"intervals": 30, "t_final": 12.0, "substeps": 2}
    planner = Planner(restoring, **opts)
    limited = restoring.params.replace(thrust_min=-3.5, thrust_max=3.5)
    np.testing.assert_array_equal(planner.vehicle_problem(limited).thrust_max, [3.5] * 4)
    free = planner.solve(TARGET)
    assert np.max(np.abs(free.trajectory.thrust)) > 3.5  # without the limit it needs more
    result = planner.solve(TARGET, params=limited)
    own = Planner(build_model(limited, terms="restoring"), **opts).solve(TARGET)
    assert_same_plan(result, own)
    thrust = result.trajectory.thrust
    assert np.max(np.abs(thrust)) <= 3.5 + 1e-6 and np.max(np.abs(thrust)) > 3.5 - 1e-6
    assert result.trajectory.meta["planner"]["thrust_max"] == [3.5] * 4
    assert planner.describe()["thrust_max"] == [40.0] * 4  # the planner's own vehicle's
    assert max(planner.resimulation_error(result)) < 1e-4  # as the saturating vehicle
    warm = planner.solve([10.3, 5.2, 2.1, 0, 0, D(47)], warm_start=free, params=limited.to_vector())
    assert warm.success, warm.message
    assert np.max(np.abs(warm.trajectory.thrust)) <= 3.5 + 1e-6
    # the reach is the vehicle's: 8 N move 28.6 kg at most 10.1 m in 12 s
    weak = restoring.params.replace(thrust_min=-2.0, thrust_max=2.0)
    with pytest.raises(InfeasibleRequestError, match=r"too far for the thrust: 11\.4 m") as info:
        planner.solve(TARGET, params=weak)
    assert "8 N of total thrust" in info.value.reason
    with pytest.raises(InfeasibleRequestError, match="too far for the thrust"):
        planner.check(None, TARGET, params=weak.to_vector())


def test_the_reference_cost_for_the_papers_vehicle_from_any_planner(
    restoring: VehicleModel,
) -> None:
    """J = 258.94 N^2 s for the paper's vehicle (restoring model, rest to (10, 5, 2) m, yaw
    45 deg, 20 s, 100 intervals), also from a planner built for a heavier vehicle and given
    the paper's numbers; plan() passes them through to the planner it keeps."""
    heavy = build_model(VehicleParams(mass=35.0, Iyy=4.0, Izz=4.0), terms="restoring")
    planner = Planner(heavy, **REFERENCE)
    for params in (VehicleParams(), restoring.p):
        result = planner.solve(TARGET, params=params)
        assert result.success and result.cost == pytest.approx(258.94, abs=0.01)
    assert planner.solve(TARGET).cost > 300.0  # its own, heavier vehicle costs more
    reference = plan(restoring, TARGET, **REFERENCE)
    held = planner_for(restoring, **REFERENCE)
    solver, entries = held.nlp_solver, len(PLANNERS)
    through = plan(restoring, TARGET, params=heavy.params, **REFERENCE)
    assert held.nlp_solver is solver and len(PLANNERS) == entries
    assert through.cost == pytest.approx(planner.solve(TARGET).cost, rel=COST_RTOL)
    assert reference.cost == pytest.approx(258.94, abs=0.01)


def test_a_vehicle_of_another_structure_is_refused_in_words(
    restoring: VehicleModel, full: VehicleModel
) -> None:
    """Refused before anything is built, naming params (or current)."""
    planner = Planner(restoring, intervals=10, t_final=10.0, substeps=1)
    p = restoring.p
    layout = restoring.parametric.layout

    def with_entry(name: str, value: float) -> np.ndarray:
        out = p.copy()
        out[layout.index(name)] = value
        return out

    cases: list[tuple[Any, str, str]] = [
        (VehicleParams(r_g=(0.0, 0.0, 0.01)), "params", "another structure than the planner's "
         "(cg_at_origin False, not True): its NLP is another one, so build a planner for it"),
        (VehicleParams(strip_points=6), "params", "strip_points 6, not 8"),
        (VehicleParams(thruster_time_constant=0.2), "params", "must have no thruster lag"),
        (with_entry("thrusters.time_constant", 0.2), "params", "must have no thruster lag"),
        (with_entry("rigid_body.r_g[2]", 0.01), "params", "centre of gravity off the origin"),
        (with_entry("rigid_body.mass", -1.0), "params",
         "is not a vehicle: VehicleParams.mass must be"),
        (with_entry("rigid_body.mass", np.nan), "params", "NaN"),
        (p[:-1], "params", f"{p.size}"),
        ("restoring", "params", "must be"),
    ]  # fmt: skip
    for bad, argument, words in cases:
        with pytest.raises(InputError) as info:
            planner.solve(TARGET, params=bad)
        assert info.value.argument == argument, str(info.value)
        assert str(info.value).startswith(f"{argument} ") and words in str(info.value), str(
            info.value
        )
    one_way = Planner(restoring, intervals=10, thrust_min=0.0)
    backwards = VehicleParams(thrust_min=-5.0, thrust_max=-1.0)
    with pytest.raises(InputError, match="params has thrust bounds that make thrust_min and "
                       "thrust_max leave no thrust") as info:  # fmt: skip
        one_way.solve(TARGET, params=backwards)
    with pytest.raises(InputError, match="current needs a model with the 'current' term"):
        planner.solve(TARGET, current=(0.1, 0.0, 0.0))
    with pytest.raises(InputError, match=r"current must be .*3.*\(m/s\)"):
        Planner(full, intervals=10).solve(TARGET, current=(0.1, 0.0))
    assert not planner.built and not one_way.built
