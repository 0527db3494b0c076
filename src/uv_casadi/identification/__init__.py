"""Parameter identification: from recorded runs to the vehicle's numbers, and experiment design.

:func:`identify` fits chosen entries of the parameter vector ``p`` (the keys
of ``uv-casadi params``: ``hydrodynamics.cd_axial``,
``hydrodynamics.added_mass[0]``, ``thrusters.gain``), and per run a
constant current, to one or several :class:`Experiment` records by
multiple-shooting least squares with CasADi's exact Jacobians (constrained
Gauss-Newton).  Its :class:`IdentificationResult` holds the estimates,
standard errors and correlations from the Gauss-Newton information, the
residuals per channel and an identifiability report naming in words the
combinations the data cannot separate.  :func:`design_experiment` builds a
thrust history that makes chosen numbers identifiable (D-optimal).  Start with::

    from uv_casadi import VehicleParams, build_model
    from uv_casadi.closedloop import Plant
    from uv_casadi.identification import identify, record_experiment
    truth = VehicleParams(cd_axial=0.4)
    run, _ = record_experiment(Plant(truth, disturbance=[0] * 6), [10, 10, 10, 10], 30.0, seed=1)
    fit = identify(build_model(terms="full"), [run], ["hydrodynamics.cd_axial"])
    print(fit.summary())
"""

from __future__ import annotations

from .design import ExperimentDesign, baseline_information, design_experiment
from .experiment import (
    CHANNELS,
    DEFAULT_NOISE,
    Experiment,
    channel_noise,
    read_experiment,
    record_experiment,
)
from .fit import (
    Combination,
    IdentifiabilityReport,
    IdentificationResult,
    estimate_names,
    expected_information,
    identify,
)

__all__ = [
    "CHANNELS",
    "DEFAULT_NOISE",
    "Combination",
    "Experiment",
    "ExperimentDesign",
    "IdentifiabilityReport",
    "IdentificationResult",
    "baseline_information",
    "channel_noise",
    "design_experiment",
    "estimate_names",
    "expected_information",
    "identify",
    "read_experiment",
    "record_experiment",
]
