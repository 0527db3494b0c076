"""Thrust laws the closed-loop tests fly: the autopilot on a zig-zag."""

from __future__ import annotations

import numpy as np

from uv_casadi.analysis import Autopilot


class Zigzag:
    """The autopilot flying a zig-zag: heading +-amplitude about north, switched every half period.

    A feedback law ``thrust(t, estimate)`` for :func:`run_closed_loop`; the
    turns make the current observable in both directions.
    """

    def __init__(self, pilot: Autopilot, amplitude: float, half_period: float) -> None:
        self.pilot = pilot
        self.amplitude = amplitude
        self.half_period = half_period

    def __call__(self, t: float, state: np.ndarray) -> np.ndarray:
        leg = int(t // self.half_period) % 2
        self.pilot.heading = self.amplitude if leg == 0 else -self.amplitude
        return self.pilot(t, state)
