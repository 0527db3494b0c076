"""The water's velocity the plant feels: constant, or slowly varying as a seeded random walk.

:class:`OceanCurrent` gives the current (NED, m/s) held over each plant step
of a run.  Its horizontal components follow a random walk (a Wiener process
of intensity ``walk``, m/s per sqrt(s)), optionally pulled back to the mean
``velocity`` with a correlation time (a first-order Gauss-Markov process, so
the current wanders but does not drift away); the vertical component stays
at ``velocity[2]``.  ``walk = 0`` (default) is a constant current.

The random walk is exact on the plant's grid: over a step ``dt``::

    c_{k+1} = c_mean + a (c_k - c_mean) + s xi_k,   xi_k ~ N(0, I_2)
    a = exp(-dt / tau),   s = walk sqrt(tau (1 - a^2) / 2)     (s = walk sqrt(dt) for tau = inf)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..validation import check_number, check_vector

__all__ = ["OceanCurrent"]


@dataclass(frozen=True)
class OceanCurrent:
    """A current in NED: its starting (and mean) velocity and how it wanders.

    Parameters
    ----------
    velocity : 3 floats, optional
        Current at t = 0, and its mean (m/s), [north, east, down].  Default 0.
    walk : float, optional
        Intensity of the horizontal random walk (m/s per sqrt(s)): after T
        seconds each horizontal component has wandered by ``walk sqrt(T)``
        (one standard deviation, for T well below the correlation time).
        Default 0, a constant current.
    correlation_time : float or None, optional
        Time constant (s) of the pull back to ``velocity``; ``None`` (default)
        is a pure random walk.

    Raises
    ------
    InputError
        On a non-finite velocity, a negative walk or a non-positive
        correlation time, naming the field.
    """

    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    walk: float = 0.0
    correlation_time: float | None = None

    def __post_init__(self) -> None:
        vel = check_vector(
            "OceanCurrent.velocity", self.velocity, 3, unit="m/s", what="[north, east, down]"
        )
        object.__setattr__(self, "velocity", (float(vel[0]), float(vel[1]), float(vel[2])))
        walk = check_number("OceanCurrent.walk", self.walk, unit="m/s/sqrt(s)", non_negative=True)
        object.__setattr__(self, "walk", walk)
        if self.correlation_time is not None:
            tau = check_number(
                "OceanCurrent.correlation_time", self.correlation_time, unit="s", positive=True
            )
            object.__setattr__(self, "correlation_time", tau)

    @property
    def is_constant(self) -> bool:
        """No random walk."""
        return self.walk == 0.0

    def profile(
        self,
        n_steps: int,
        dt: float,
        rng: np.random.Generator,
        start: np.ndarray | None = None,
    ) -> np.ndarray:
        """The current held over each of ``n_steps`` steps of ``dt`` (s).

        Parameters
        ----------
        n_steps : int
        dt : float
        rng : numpy.random.Generator
            The source of the walk (unused when constant): two standard
            normal draws per step, so a run cut into pieces draws what one
            piece would.
        start : array (3,), optional
            The current at the start (to continue a walk); default
            ``velocity``.

        Returns
        -------
        numpy.ndarray, shape (n_steps + 1, 3)
            Row 0 is ``start``, row k the current over step k (row
            ``n_steps`` is its value at the end); NED, m/s.
        """
        out = np.empty((n_steps + 1, 3))
        out[:] = self.velocity
        if start is not None:
            out[0] = start
        if self.is_constant or n_steps == 0:
            out[:] = out[0]
            return out
        tau = self.correlation_time
        mean = np.array(self.velocity[:2])
        dev = out[0, :2] - mean
        if tau is None:
            kicks = (self.walk * math.sqrt(dt)) * rng.standard_normal((n_steps, 2))
            out[1:, :2] = mean + dev + np.cumsum(kicks, axis=0)
            return out
        a = math.exp(-dt / tau)
        kicks = (self.walk * math.sqrt(tau * (1.0 - a * a) / 2.0)) * rng.standard_normal(
            (n_steps, 2)
        )
        for k in range(n_steps):
            dev = a * dev + kicks[k]
            out[k + 1, :2] = mean + dev
        return out
