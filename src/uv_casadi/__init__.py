"""uv_casadi: the four-thruster, rudderless underwater drone, in CasADi.

The 6-DOF model of the ENSEM Casablanca "four-propellers underwater drone"
built symbolically (Euler-angle or quaternion kinematics, restoring forces,
the 6x4 thrust matrix, added mass, Coriolis, damping, currents), a compiled
RK4 simulator, the paper's thrust cases, exact linearisation and the LQR
autopilot (:mod:`uv_casadi.analysis`) and optimal manoeuvres
(:mod:`uv_casadi.ocp`).  The subpackages follow the flow of data:
:mod:`uv_casadi.model` (parameters, parameter files, hydrodynamics,
kinematics, the symbolic model) -> :mod:`uv_casadi.simulation` (integrators,
compiled code, :func:`simulate`, results) -> :mod:`uv_casadi.analysis` and
:mod:`uv_casadi.ocp` -> :mod:`uv_casadi.closedloop` (plant, sensors,
estimator) -> :mod:`uv_casadi.plotting` -> :mod:`uv_casadi.cli`.
Start with::

    from uv_casadi import VehicleParams, build_model, simulate
    model = build_model(VehicleParams(), terms="restoring")
    traj = simulate(model, [14, 21, 33, 22], t_final=20.0, dt=0.01)
    traj.plot("case2.png")
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from . import _compat
from .errors import (
    CacheWarning,
    CompilationError,
    CompilerWarning,
    EulerSingularityError,
    InfeasibleRequestError,
    InputError,
    NonFiniteStateError,
    SimulationError,
    UvCasadiError,
)
from .model import (
    PRESETS,
    TERMS,
    ThrusterLayout,
    VehicleModel,
    VehicleParams,
    build_model,
    paper_thruster_layout,
)
from .simulation import (
    PAPER_CASES,
    RK4,
    ButcherTableau,
    Rollout,
    Trajectory,
    make_rollout,
    make_step,
    simulate,
)

_compat.install()

try:
    __version__ = version("uv_casadi")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.1.0"

__all__ = [
    "PAPER_CASES",
    "PRESETS",
    "RK4",
    "TERMS",
    "ButcherTableau",
    "CacheWarning",
    "CompilationError",
    "CompilerWarning",
    "EulerSingularityError",
    "InfeasibleRequestError",
    "InputError",
    "NonFiniteStateError",
    "Rollout",
    "SimulationError",
    "ThrusterLayout",
    "Trajectory",
    "UvCasadiError",
    "VehicleModel",
    "VehicleParams",
    "__version__",
    "build_model",
    "make_rollout",
    "make_step",
    "paper_thruster_layout",
    "simulate",
]
