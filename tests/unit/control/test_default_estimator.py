"""closed_loop's estimator, :func:`uv_casadi.control.default_estimator`."""

from __future__ import annotations

import numpy as np
import pytest

from uv_casadi import build_model
from uv_casadi.closedloop import DEFAULT_PROCESS_NOISE, SensorSuite
from uv_casadi.control import (
    LEARNT_CURRENT_THRESHOLD,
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
    x0) give the same estimates bit for bit.  The filter learns the vehicle (the thrust lag
    and every number of mismatch_params, tuned by LEARNT_MODEL_ERROR on calm-sea noise), and
    the reference, which has no threshold of its own, takes its LEARNT_CURRENT_THRESHOLD for
    the run; ``learn=False`` is the plain filter (20 % of the model's accelerations) and its
    run the DEFAULT_CURRENT_THRESHOLD."""
    from uv_casadi.control import DEFAULT_CURRENT_THRESHOLD, LEARNT_MODEL_ERROR, mismatch_params

    model = build_model(terms="full")
    x0 = np.zeros(12)
    x0[:3] = (0.5, -0.2, 1.0)
    ekf = default_estimator(model, x0)
    assert ekf.estimate_thrust_lag is True
    assert ekf.estimate_params == mismatch_params(model)
    assert ekf.model_error == LEARNT_MODEL_ERROR == (0.05, 0.2)
    assert tuple(ekf.process_noise) == tuple(DEFAULT_PROCESS_NOISE)
    np.testing.assert_array_equal(ekf.estimate0, x0)
    plain = default_estimator(model, x0, learn=False)
    assert plain.model_error == MISMATCH_MODEL_ERROR == (0.2, 0.2)
    assert plain.estimate_thrust_lag is False and plain.estimate_params is None
    runs = []
    reference = Reference.hold([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    assert reference.current_threshold is None
    for estimator in (None, ekf, plain):
        plant, _ = draw_plant(model.params, 1, disturbance=(0.0,) * 6)
        mpc = NonlinearMPC(model, reference)
        runs.append(closed_loop(mpc, plant, sensors="default", estimator=estimator,
                                t_final=1.0, x0=x0, seed=4))  # fmt: skip
        assert mpc.reference is reference  # put back after the run
    np.testing.assert_array_equal(runs[0].estimate, runs[1].estimate)
    assert runs[0].meta["estimator"]["model_error"] == [0.05, 0.2]
    wanted = (LEARNT_CURRENT_THRESHOLD, LEARNT_CURRENT_THRESHOLD, DEFAULT_CURRENT_THRESHOLD)
    for run, want in zip(runs, wanted, strict=True):
        assert run.reference is not None and run.reference.current_threshold == want
        assert run.controller["held_heading"]["current_threshold"] == want
    assert runs[2].meta["estimator"]["model_error"] == [0.2, 0.2]
    assert runs[0].meta["estimator"]["estimate_thrust_lag"] is True
    assert runs[2].meta["estimator"]["estimate_thrust_lag"] is False


def test_bad_arguments_are_named() -> None:
    model = build_model(terms="full")
    with pytest.raises(InputError) as err:
        default_estimator(model, [0.0] * 6)
    assert err.value.argument == "x0"
    with pytest.raises(InputError) as err:
        default_estimator("full")  # type: ignore[arg-type]
    assert err.value.argument == "model"
    with pytest.raises(InputError, match="True or False, got 'yes'") as err:
        default_estimator(model, learn="yes")  # type: ignore[arg-type]
    assert err.value.argument == "learn"


def test_closed_loop_hands_the_estimated_numbers_to_the_nmpc_for_the_run_only() -> None:
    """With an estimator of the numbers, closed_loop gives the NMPC the estimator's
    ``params_estimate_`` before every step (a recording subclass sees each: the last, of
    0.9 s, near the estimate at the end), and puts its own numbers back after the run;
    without one it never calls ``set_params``."""
    from uv_casadi.control import mismatch_params

    model = build_model(terms="full")
    seen: list[np.ndarray] = []

    class Recording(NonlinearMPC):
        def set_params(self, p: object) -> None:
            seen.append(np.array(p, dtype=float))
            super().set_params(p)

    plant, _ = draw_plant(model.params, 1, disturbance=(0.0,) * 6)
    mpc = Recording(model, Reference.hold([1.0, 0.0, 1.0, 0.0, 0.0, 0.0]), intervals=10)
    ekf = default_estimator(model, estimate_params=mismatch_params(model))
    closed_loop(mpc, plant, sensors="perfect", estimator=ekf, t_final=1.0, seed=2)
    assert len(seen) == 10 + 1  # ten steps, then the model's own p back
    np.testing.assert_array_equal(seen[-1], np.asarray(model.p))
    assert np.any(seen[-2] != np.asarray(model.p))  # the numbers did move
    # the last step's are the estimate of 0.9 s; the estimate moved on over the last period
    finite = np.isfinite(seen[-2])  # (the unbounded thrusts' bounds are infinite)
    end = ekf.params_estimate_
    assert end is not None
    np.testing.assert_allclose(seen[-2][finite], end[finite], rtol=0.02)
    np.testing.assert_array_equal(mpc.params, np.asarray(model.p))
    seen.clear()
    plain = default_estimator(model, learn=False)
    closed_loop(mpc, plant, sensors="perfect", estimator=plain, t_final=0.5, seed=2)
    assert seen == []


def test_current_threshold_for_trusts_only_the_filter_that_learns_lag_and_numbers() -> None:
    """LEARNT_CURRENT_THRESHOLD for a filter learning the lag and every number of
    mismatch_params (more is allowed); DEFAULT_CURRENT_THRESHOLD for the plain one, for one
    learning only the lag or only some numbers, and for none."""
    from uv_casadi.control import (
        DEFAULT_CURRENT_THRESHOLD,
        LEARNT_CURRENT_THRESHOLD,
        current_threshold_for,
        default_estimator,
        mismatch_params,
    )

    model = build_model(terms="full")
    every = mismatch_params(model)
    some = dict(list(every.items())[:3])
    cases = [
        (None, DEFAULT_CURRENT_THRESHOLD),
        (default_estimator(model), LEARNT_CURRENT_THRESHOLD),
        (default_estimator(model, learn=False), DEFAULT_CURRENT_THRESHOLD),
        (default_estimator(model, learn=False, estimate_thrust_lag=True),
         DEFAULT_CURRENT_THRESHOLD),
        (default_estimator(model, learn=False, estimate_params=every),
         DEFAULT_CURRENT_THRESHOLD),
        (default_estimator(model, estimate_thrust_lag=False), DEFAULT_CURRENT_THRESHOLD),
        (default_estimator(model, estimate_thrust_lag=True, estimate_params=some),
         DEFAULT_CURRENT_THRESHOLD),
        (default_estimator(model, estimate_thrust_lag=True, estimate_params=every),
         LEARNT_CURRENT_THRESHOLD),
        (default_estimator(model, estimate_thrust_lag=True,
                           estimate_params={**every, "hydrodynamics.added_mass": 0.3}),
         LEARNT_CURRENT_THRESHOLD),
    ]  # fmt: skip
    for estimator, want in cases:
        assert current_threshold_for(estimator) == want
    with pytest.raises(InputError, match="estimator"):
        current_threshold_for("ekf")  # type: ignore[arg-type]


def test_default_estimator_tunes_the_filter_that_learns_the_vehicle_by_what_is_left() -> None:
    """The same rule as the threshold's: a filter learning the lag and every number of
    mismatch_params gets LEARNT_MODEL_ERROR (5 % of the forces without thrust, 20 % of
    the thrust's) and LEARNT_CURRENT_NOISE (a quarter of the
    default); any other keeps MISMATCH_MODEL_ERROR and DEFAULT_CURRENT_NOISE; a value given
    is kept either way, and a bad one is named when the filter starts."""
    from uv_casadi.closedloop import DEFAULT_CURRENT_NOISE
    from uv_casadi.control import (
        LEARNT_CURRENT_NOISE,
        LEARNT_MODEL_ERROR,
        current_threshold_for,
        mismatch_params,
    )

    model = build_model(terms="full")
    every = mismatch_params(model)
    assert LEARNT_MODEL_ERROR == (0.05, 0.2)
    assert np.isclose(4 * LEARNT_CURRENT_NOISE, DEFAULT_CURRENT_NOISE)
    filters = [
        default_estimator(model, learn=False),
        default_estimator(model, learn=False, estimate_thrust_lag=True),
        default_estimator(model, learn=False, estimate_params=every),
        default_estimator(model, estimate_thrust_lag=True,
                          estimate_params=dict(list(every.items())[:3])),
        default_estimator(model, estimate_thrust_lag=True, estimate_params=every),
        default_estimator(model),
    ]  # fmt: skip
    for ekf in filters:
        learns = current_threshold_for(ekf) == LEARNT_CURRENT_THRESHOLD
        assert learns == (ekf in filters[-2:])
        assert tuple(ekf.model_error) == (LEARNT_MODEL_ERROR if learns else MISMATCH_MODEL_ERROR)
        assert ekf.current_noise == (LEARNT_CURRENT_NOISE if learns else DEFAULT_CURRENT_NOISE)
    # the same names with other spreads still learn the vehicle; another vehicle's own set too
    wider = {**every, "hydrodynamics.added_mass": 0.3}
    more = default_estimator(model, estimate_thrust_lag=True, estimate_params=wider)
    assert tuple(more.model_error) == LEARNT_MODEL_ERROR
    from uv_casadi.model import load_params

    remus = build_model(load_params("remus100"), terms="full")
    theirs = default_estimator(remus, estimate_thrust_lag=True,
                               estimate_params=mismatch_params(remus))  # fmt: skip
    assert theirs.current_noise == LEARNT_CURRENT_NOISE
    # not learning (empty, not a dict, a lag flag that is not True): the others' tuning, and
    # the filter, not the tuning rule, names what is wrong when it starts
    for lag, params, name in ((True, {}, "estimate_params"), (True, 5, "estimate_params")):
        odd = default_estimator(model, estimate_thrust_lag=lag, estimate_params=params)  # type: ignore[arg-type]
        assert tuple(odd.model_error) == MISMATCH_MODEL_ERROR
        with pytest.raises(InputError) as err:
            odd.start(0.0, sensors=SensorSuite.perfect())
        assert err.value.argument == name
    # a lag flag is True, False (numpy's too) or None, named at once otherwise
    for flag in (1, "yes", 0.0):
        with pytest.raises(InputError, match="True, False or None") as err:
            default_estimator(model, estimate_thrust_lag=flag)  # type: ignore[arg-type]
        assert err.value.argument == "estimate_thrust_lag"
    numpy_flag = default_estimator(model, estimate_thrust_lag=np.True_, estimate_params=every)
    assert numpy_flag.estimate_thrust_lag is True
    assert tuple(numpy_flag.model_error) == LEARNT_MODEL_ERROR
    assert current_threshold_for(numpy_flag) == LEARNT_CURRENT_THRESHOLD
    mine = default_estimator(model, estimate_thrust_lag=True, estimate_params=every,
                             model_error=(0.3, 0.1), current_noise=0.001)  # fmt: skip
    assert tuple(mine.model_error) == (0.3, 0.1) and mine.current_noise == 0.001
    plain = default_estimator(model, learn=False, model_error=(0.01, 0.01), current_noise=0.0)
    assert tuple(plain.model_error) == (0.01, 0.01) and plain.current_noise == 0.0
    for bad, name in (({"current_noise": -1.0}, "current_noise"),
                      ({"model_error": (0.1,)}, "model_error")):  # fmt: skip
        with pytest.raises(InputError) as err:
            default_estimator(model, **bad).start(0.0, sensors=SensorSuite.perfect())
        assert err.value.argument == name


def test_mismatch_params_leaves_out_what_is_zero_in_the_model() -> None:
    """The paper's vehicle: all ten numbers; REMUS 100 (its CB at the origin, its CG below):
    the CB's height left out (0: no factor moves it), one gain per thruster kept, and the
    filter takes the dict."""
    from uv_casadi.control import mismatch_params
    from uv_casadi.model import load_params

    paper = mismatch_params(build_model(terms="full"))
    assert paper == mismatch_params() and len(paper) == 10
    assert paper["hydrostatics.r_b[2]"] == 0.2 and paper["thrusters.gain[3]"] == 0.05
    remus = build_model(load_params("remus100"), terms="full")
    assert remus.params.center_of_buoyancy[2] == 0.0
    theirs = mismatch_params(remus)
    assert "hydrostatics.r_b[2]" not in theirs
    assert sum(k.startswith("thrusters.gain[") for k in theirs) == remus.n_thrusters
    default_estimator(remus, estimate_params=theirs).start(0.0, sensors=SensorSuite.perfect())
    with pytest.raises(InputError) as err:
        mismatch_params("full")  # type: ignore[arg-type]
    assert err.value.argument == "model"


def test_closed_loop_puts_the_reference_back_and_serves_a_forwarding_controller() -> None:
    """The reference a run filled in with its estimator's threshold is the controller's own
    again after the run, also when the run raises (here from ``progress``), and so are its
    numbers.  A controller that forwards ``reference``, ``set_params`` and ``params`` to an
    NMPC (as ``bench_mpc.py --oracle``'s does) gets the learnt numbers at every step and its
    NMPC the threshold; a TrackingLQR, which takes neither numbers nor a current, gets the
    plain filter by default (learning would buy it nothing but the cost)."""
    from uv_casadi.control import DEFAULT_CURRENT_THRESHOLD, TrackingLQR

    model = build_model(terms="full")
    reference = Reference.hold([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    mpc = NonlinearMPC(model, reference, intervals=10)
    plant, _ = draw_plant(model.params, 1, disturbance=(0.0,) * 6)

    def boom(k: int, n: int) -> None:
        if k == 3:
            assert mpc.reference.current_threshold == LEARNT_CURRENT_THRESHOLD  # the run's
            assert np.any(mpc.params != np.asarray(model.p))  # the learnt numbers
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        closed_loop(mpc, plant, sensors="perfect", t_final=1.0, seed=2, progress=boom)
    assert mpc.reference is reference
    np.testing.assert_array_equal(mpc.params, np.asarray(model.p))

    class Forwarding:
        """An NMPC behind a wrapper: what it does not have is the NMPC's."""

        def __init__(self, inner: NonlinearMPC) -> None:
            self.inner = inner
            self.calls = 0

        def __getattr__(self, name: str) -> object:
            return getattr(self.inner, name)

        @property
        def reference(self) -> Reference:
            return self.inner.reference

        @reference.setter
        def reference(self, value: Reference) -> None:
            self.inner.reference = value

        def set_params(self, p: object) -> None:
            self.calls += 1
            self.inner.set_params(p)

    wrapped = Forwarding(mpc)
    run = closed_loop(wrapped, plant, sensors="perfect", t_final=1.0, seed=2)  # type: ignore[arg-type]
    assert wrapped.calls == 10 + 1  # ten steps, then the NMPC's own numbers back
    assert run.controller["held_heading"]["current_threshold"] == LEARNT_CURRENT_THRESHOLD
    assert mpc.reference is reference and "reference" not in vars(wrapped)
    lqr = TrackingLQR(model, reference)
    baseline = closed_loop(lqr, plant, sensors="perfect", t_final=1.0, seed=2)
    assert baseline.meta["estimator"]["estimate_thrust_lag"] is False
    assert baseline.meta["estimator"]["model_error"] == list(MISMATCH_MODEL_ERROR)
    assert baseline.reference is not None
    assert baseline.reference.current_threshold == DEFAULT_CURRENT_THRESHOLD
