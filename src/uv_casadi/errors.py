"""The exceptions and warnings of :mod:`uv_casadi`: one hierarchy for the package.

Every error raised on purpose is a :class:`UvCasadiError`:

- :class:`InputError` (a :class:`ValueError`): an argument, a parameter or a
  file's content is not what was expected.  It carries the name of the
  Python argument (``argument``) and what was wrong with it (``detail``), so
  that a front end (the command line) can name its own flag for it.
- :class:`InfeasibleRequestError` (a :class:`ValueError`): a well-formed
  request that the vehicle cannot meet, refused before any solving, with the
  physical reason.
- :class:`SimulationError` (a :class:`RuntimeError`): a simulation stopped
  before its final time; it carries the time and the part computed before.
- :class:`CompilationError` (a :class:`RuntimeError`): no C compiler, or the
  generated code did not build or load.

:class:`CompilerWarning` says that the interpreted code is used instead of
compiled code; :class:`CacheWarning` that a damaged cache entry is rebuilt.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "CacheWarning",
    "CompilationError",
    "CompilerWarning",
    "EulerSingularityError",
    "InfeasibleRequestError",
    "InputError",
    "NonFiniteStateError",
    "SimulationError",
    "UvCasadiError",
]


class UvCasadiError(Exception):
    """Base class of every error this package raises on purpose."""


class InputError(UvCasadiError, ValueError):
    """An argument, a parameter or a file's content is not what was expected.

    Parameters
    ----------
    argument : str
        The name of the Python argument (``"dt"``, ``"x0"``), or of the
        parameter-file key (``"[rigid_body].mass"``), that is wrong.
    detail : str
        What was expected and what came, phrased to follow the name:
        ``"must be a positive number (s), got -1"``.
    source : str, optional
        Where the value came from, when it is not a Python argument (``"params
        file vehicle.toml"``).

    The message is ``f"{argument} {detail}"``, preceded by ``f"{source}: "``
    when there is a source; the three stay available as attributes.
    """

    def __init__(self, argument: str, detail: str, *, source: str | None = None) -> None:
        message = f"{argument} {detail}"
        super().__init__(f"{source}: {message}" if source else message)
        self.argument = argument
        self.detail = detail
        self.source = source

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across processes
        return (_rebuild_input_error, (type(self), self.argument, self.detail, self.source))


def _rebuild_input_error(
    cls: type[InputError], argument: str, detail: str, source: str | None
) -> InputError:
    return cls(argument, detail, source=source)


class InfeasibleRequestError(UvCasadiError, ValueError):
    """A request the vehicle cannot meet, refused before solving; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class SimulationError(UvCasadiError, RuntimeError):
    """A simulation stopped before its final time.

    Attributes
    ----------
    time : float
        Simulation time (s) of the first state that could not be accepted.
    step : int
        Index of that state on the time grid (0 is the initial state).
    trajectory : Trajectory or None
        The part of the run computed before the failure, when there is one.
    """

    def __init__(self, message: str, *, time: float, step: int) -> None:
        super().__init__(message)
        self.time = float(time)
        self.step = int(step)
        self.trajectory: Any = None

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across processes, with its partial run
        return (
            _rebuild_simulation_error,
            (type(self), str(self), self.time, self.step),
            {"trajectory": self.trajectory},
        )


def _rebuild_simulation_error(
    cls: type[SimulationError], message: str, time: float, step: int
) -> SimulationError:
    return cls(message, time=time, step=step)


class NonFiniteStateError(SimulationError):
    """The state became NaN or infinite."""


class EulerSingularityError(SimulationError):
    """Euler-angle kinematics (eq. 6) reached the pitch singularity theta = +-90 deg."""


class CompilationError(UvCasadiError, RuntimeError):
    """No working C compiler, or the generated code did not build or load."""


class CacheWarning(UserWarning):
    """A damaged entry of the compiled-code cache was found and is built again."""


class CompilerWarning(UserWarning):
    """No C compiler could build the code; the interpreted CasADi function is used."""
