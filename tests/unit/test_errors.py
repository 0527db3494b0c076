"""The exception hierarchy: what each error is, what it carries, that it crosses processes."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import uv_casadi
from uv_casadi.errors import (
    CompilationError,
    CompilerWarning,
    EulerSingularityError,
    InfeasibleRequestError,
    InputError,
    NonFiniteStateError,
    SimulationError,
    UvCasadiError,
)

# each error -> the built-in exception a caller may already catch it as
BUILTIN_BASE: dict[type[UvCasadiError], type[Exception]] = {
    InputError: ValueError,
    InfeasibleRequestError: ValueError,
    SimulationError: RuntimeError,
    NonFiniteStateError: RuntimeError,
    EulerSingularityError: RuntimeError,
    CompilationError: RuntimeError,
}

PROTOCOLS = range(2, pickle.HIGHEST_PROTOCOL + 1)


@pytest.mark.parametrize("error", list(BUILTIN_BASE), ids=lambda e: e.__name__)
def test_every_error_is_a_uv_casadi_error_and_its_builtin(error: type[UvCasadiError]) -> None:
    assert issubclass(error, UvCasadiError) and issubclass(error, BUILTIN_BASE[error])
    # and is exported, the same class, at the top of the package
    assert getattr(uv_casadi, error.__name__) is error
    assert error.__name__ in uv_casadi.__all__


def test_the_two_families_do_not_mix() -> None:
    """Bad input is a ValueError, never a RuntimeError; a failed run the reverse."""
    for bad_input in (InputError, InfeasibleRequestError):
        assert not issubclass(bad_input, RuntimeError)
    for failed_run in (SimulationError, CompilationError):
        assert not issubclass(failed_run, ValueError)
    assert issubclass(NonFiniteStateError, SimulationError)
    assert issubclass(EulerSingularityError, SimulationError)
    assert not issubclass(InputError, InfeasibleRequestError)
    assert not issubclass(InfeasibleRequestError, InputError)


def test_compiler_warning_is_a_warning_not_an_error() -> None:
    assert issubclass(CompilerWarning, UserWarning)
    assert not issubclass(CompilerWarning, UvCasadiError)
    assert uv_casadi.CompilerWarning is CompilerWarning


def test_input_error_carries_argument_and_detail() -> None:
    err = InputError("dt", "must be a positive number (s), got -1")
    assert err.argument == "dt"
    assert err.detail == "must be a positive number (s), got -1"
    assert str(err) == "dt must be a positive number (s), got -1"
    with pytest.raises(ValueError, match=r"^dt must be a positive number \(s\), got -1$"):
        raise err


def test_input_error_from_a_file_names_its_source() -> None:
    detail = "must be a positive number (kg), got -1.0"
    err = InputError("[rigid_body].mass", detail, source="params file v.toml")
    assert str(err) == f"params file v.toml: [rigid_body].mass {detail}"
    assert (err.argument, err.detail, err.source) == (
        "[rigid_body].mass",
        detail,
        "params file v.toml",
    )
    assert InputError("dt", "must be positive").source is None


@pytest.mark.parametrize("protocol", PROTOCOLS)
@pytest.mark.parametrize("source", [None, "params file v.toml"])
def test_input_error_pickles_round_trip(protocol: int, source: str | None) -> None:
    err = InputError("[rigid_body].mass", "must be a positive number (kg), got -1.0", source=source)
    back = pickle.loads(pickle.dumps(err, protocol=protocol))
    assert type(back) is InputError
    assert (back.argument, back.detail, back.source) == (err.argument, err.detail, source)
    assert str(back) == str(err)


def test_simulation_error_carries_time_and_step() -> None:
    err = NonFiniteStateError("the state is not finite at t = 0.25 s", time=0.25, step=25)
    assert (err.time, err.step) == (0.25, 25)
    assert isinstance(err.time, float) and isinstance(err.step, int)
    assert err.trajectory is None  # the caller attaches the part computed before
    assert str(err) == "the state is not finite at t = 0.25 s"
    with pytest.raises(TypeError):
        SimulationError("no time given")  # type: ignore[call-arg]
    # a numpy time comes out as a Python float
    singular = EulerSingularityError("pitch at 90 deg", time=np.float64(1.5), step=150)
    assert type(singular.time) is float and (singular.time, singular.step) == (1.5, 150)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_infeasible_request_has_its_reason_and_pickles(protocol: int) -> None:
    reason = "the vehicle cannot reach 3 m/s: drag exceeds the thrusters' 160 N"
    err = InfeasibleRequestError(reason)
    assert err.reason == reason and str(err) == reason
    back = pickle.loads(pickle.dumps(err, protocol=protocol))
    assert type(back) is InfeasibleRequestError and back.reason == reason


def test_compilation_error_is_caught_as_a_runtime_error() -> None:
    with pytest.raises(RuntimeError, match="no C compiler found"):
        raise CompilationError("no C compiler found (set CC, or install gcc)")
    back = pickle.loads(pickle.dumps(CompilationError("cc failed: x.c:1: error")))
    assert type(back) is CompilationError and str(back) == "cc failed: x.c:1: error"


@pytest.mark.parametrize("error", [SimulationError, NonFiniteStateError, EulerSingularityError])
def test_simulation_errors_pickle_round_trip(error: type[SimulationError]) -> None:
    err = error("stopped at t = 0.25 s", time=0.25, step=25)
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is error
    assert (str(back), back.time, back.step) == (str(err), 0.25, 25)
