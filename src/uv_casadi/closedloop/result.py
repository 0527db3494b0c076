"""What a closed-loop run returns: the truth, the estimate and its covariance, on one time grid."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..simulation.results import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["ClosedLoopResult"]

_ANGLES = (3, 4, 5)


@dataclass
class ClosedLoopResult:
    """A run of plant, sensors and estimator under a thrust law.

    Every array is sampled at the control times ``t`` (the estimate after
    the samples taken at that time).

    Attributes
    ----------
    t : numpy.ndarray, shape (n + 1,)
        Control times (s), from 0.
    truth : numpy.ndarray, shape (n + 1, 12)
        The plant's true [eta; nu].
    current : numpy.ndarray, shape (n + 1, 3)
        The true current (NED, m/s).
    estimate : numpy.ndarray, shape (n + 1, m)
        The estimator's state: the 12-vector and the estimated current
        components (``state_names``).
    covariance : numpy.ndarray, shape (n + 1, m, m)
        Its covariance.
    thrust : numpy.ndarray, shape (n, n_thrusters)
        Commanded thrust over each period (N).
    actual_thrust : numpy.ndarray or None, shape (n, n_thrusters)
        The thrust acting on the hull at the start of each period, where
        the plant's gain, offset, saturation or lag make it differ.
    state_names : tuple of str
        Names of the estimate's columns.
    counts : dict
        Per sensor: samples ``scheduled``, ``lost`` (drop-outs), ``used`` and
        ``rejected`` (by the estimator's gate).
    meta : dict
        Seed, periods, the plant's and the estimator's settings.
    """

    t: np.ndarray
    truth: np.ndarray
    current: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    thrust: np.ndarray
    state_names: tuple[str, ...]
    actual_thrust: np.ndarray | None = None
    counts: dict[str, dict[str, int]] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_current(self) -> int:
        """Number of estimated current components."""
        return self.estimate.shape[1] - 12

    @property
    def true_state(self) -> np.ndarray:
        """The truth in the estimator's coordinates: [12-vector, current components], (n + 1, m)."""
        return np.hstack([self.truth, self.current[:, : self.n_current]])

    def error(self) -> np.ndarray:
        """Estimate minus truth, angles wrapped to (-pi, pi], shape (n + 1, m)."""
        err = self.estimate - self.true_state
        ang = list(_ANGLES)
        err[:, ang] = err[:, ang] - 2 * np.pi * np.ceil((err[:, ang] - np.pi) / (2 * np.pi))
        return err

    def std(self) -> np.ndarray:
        """Standard deviations of the estimate, shape (n + 1, m)."""
        return np.sqrt(np.einsum("kii->ki", self.covariance))

    def nees(self, states: Any = None) -> np.ndarray:
        """Normalised estimation error squared ``e^T P^-1 e`` at each time, shape (n + 1,).

        Parameters
        ----------
        states : sequence of int or str, optional
            A subset of the states (indices or names); default all.  Its
            NEES is that of the marginal (the sub-block of P).
        """
        err = self.error()
        cov = self.covariance
        if states is not None:
            idx = [self.state_names.index(s) if isinstance(s, str) else int(s) for s in states]
            err = err[:, idx]
            cov = cov[:, idx][:, :, idx]
        sol = np.linalg.solve(cov, err[:, :, None])[:, :, 0]
        return np.einsum("ki,ki->k", err, sol)

    def current_error(self) -> np.ndarray:
        """Estimated minus true current over the estimated components, shape (n + 1, n_current)."""
        nc = self.n_current
        return self.estimate[:, 12:] - self.current[:, :nc]

    def truth_trajectory(self) -> Trajectory:
        """The true run as a :class:`~uv_casadi.simulation.Trajectory` (control times)."""
        return self._trajectory(self.truth)

    def estimate_trajectory(self) -> Trajectory:
        """The estimated run as a :class:`~uv_casadi.simulation.Trajectory`."""
        return self._trajectory(self.estimate[:, :12])

    def _trajectory(self, state: np.ndarray) -> Trajectory:
        thrust = np.vstack([self.thrust, self.thrust[-1:]]) if len(self.thrust) else self.thrust
        return Trajectory(
            t=self.t.copy(), state=np.array(state), thrust=thrust, meta=dict(self.meta)
        )

    def plot(self, path: str | os.PathLike[str] | None = None, **kwargs: Any) -> Figure:
        """:func:`uv_casadi.plotting.plot_estimate` of this run."""
        from ..plotting import plot_estimate

        return plot_estimate(self, path, **kwargs)
