"""Analysis: exact linearisation, modes, controllability, cruise trim, the LQR autopilot."""

from __future__ import annotations

from .autopilot import DEFAULT_WEIGHTS, Autopilot, depth_heading_manoeuvre, design_autopilot
from .linearisation import (
    MOTIONS,
    Mode,
    SubspaceReport,
    controllability,
    linearize,
    modes,
    observability,
    oscillation,
)
from .trim import TrimResult, trim_cruise

__all__ = [
    "DEFAULT_WEIGHTS",
    "MOTIONS",
    "Autopilot",
    "Mode",
    "SubspaceReport",
    "TrimResult",
    "controllability",
    "depth_heading_manoeuvre",
    "design_autopilot",
    "linearize",
    "modes",
    "observability",
    "oscillation",
    "trim_cruise",
]
