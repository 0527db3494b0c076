"""Vehicles unlike the controller's model, drawn at random: :class:`Mismatch`, :func:`draw_plant`.

A controller is tested on plants whose numbers differ from its model's by
as much as a real vehicle's differ from their textbook estimates.
:func:`draw_plant` draws one from a seed: each hydrodynamic group (drag,
added mass, body lift) and the height of the centre of buoyancy scaled by a
factor uniform in ``1 +- spread``, each thruster's gain likewise, an
unmodelled first-order thrust lag, and a horizontal current of a speed up to
``current_speed`` from a uniform direction.  Weight stays equal to buoyancy
(the controller's vehicle is neutral; a heavy or light hull can hover at
rest only nose-up, which is another manoeuvre).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..closedloop.plant import DEFAULT_DISTURBANCE, Plant
from ..model.params import VehicleParams
from ..model.vector import parameter_layout
from ..validation import check_instance, check_number

__all__ = ["Mismatch", "draw_plant"]


@dataclass(frozen=True)
class Mismatch:
    """How far a drawn plant may differ from the controller's vehicle.

    Attributes
    ----------
    drag, added_mass, lift, cb_height : float
        Relative spread (-) of the axial and cross-flow drag (and linear
        damping), of the six added masses, of the body lift coefficient, and
        of the centre of buoyancy's height above the CG; default 0.2 each.
    thrust_gain : float
        Relative spread of each thruster's gain; default 0.05.
    lag : float
        The plant's thrust time constant (s), unknown to the controller;
        default 0.1.
    current_speed : float
        Largest horizontal current (m/s); 0 for still water.  Default 0.
    """

    drag: float = 0.2
    added_mass: float = 0.2
    lift: float = 0.2
    cb_height: float = 0.2
    thrust_gain: float = 0.05
    lag: float = 0.1
    current_speed: float = 0.0

    def __post_init__(self) -> None:
        for name in ("drag", "added_mass", "lift", "cb_height", "thrust_gain"):
            value = check_number(name, getattr(self, name), non_negative=True)
            if value >= 1:
                raise ValueError(f"{name} must be below 1, got {value}")
        check_number("lag", self.lag, unit="s", non_negative=True)
        check_number("current_speed", self.current_speed, unit="m/s", non_negative=True)


def draw_plant(
    params: VehicleParams,
    seed: int | np.random.Generator,
    mismatch: Mismatch | None = None,
    *,
    disturbance: Any = DEFAULT_DISTURBANCE,
    dt: float = 0.01,
) -> tuple[Plant, dict[str, Any]]:
    """A plant drawn around ``params`` and what was drawn.

    Parameters
    ----------
    params : VehicleParams
        The controller's vehicle.
    seed : int or numpy.random.Generator
        The draw's seed (the same seed, the same plant).
    mismatch : Mismatch, optional
        The spreads; default :class:`Mismatch()` (still water).
    disturbance : 6 floats, optional
        The plant's random accelerations (:class:`~uv_casadi.closedloop.Plant`).
    dt : float, optional
        The plant's step (s).

    Returns
    -------
    plant : Plant
    drawn : dict
        The factors (``drag``, ``added_mass``, ``lift``, ``cb_height``),
        ``thrust_gain`` (per thruster), ``lag`` (s) and ``current`` (NED, m/s).
    """
    check_instance("params", params, VehicleParams)
    mm = Mismatch() if mismatch is None else mismatch
    check_instance("mismatch", mm, Mismatch)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    n = params.n_thrusters
    layout = parameter_layout(n)
    p = params.to_vector().copy()

    def factor(spread: float) -> float:
        return float(rng.uniform(1 - spread, 1 + spread))

    drawn: dict[str, Any] = {
        "drag": factor(mm.drag),
        "added_mass": factor(mm.added_mass),
        "lift": factor(mm.lift),
        "cb_height": factor(mm.cb_height),
    }
    for key in ("hydrodynamics.cd_axial", "hydrodynamics.cd_crossflow",
                "hydrodynamics.damping_linear"):  # fmt: skip
        p[layout.entry(key).slice] *= drawn["drag"]
    p[layout.entry("hydrodynamics.added_mass").slice] *= drawn["added_mass"]
    p[layout.entry("hydrodynamics.cl_body").slice] *= drawn["lift"]
    # the CB's height above the CG: z_b - z_g (body z down), scaled about the CG
    zg = p[layout.index("rigid_body.r_g[2]")]
    zb_at = layout.index("hydrostatics.r_b[2]")
    p[zb_at] = zg + (p[zb_at] - zg) * drawn["cb_height"]
    gains = rng.uniform(1 - mm.thrust_gain, 1 + mm.thrust_gain, n)
    drawn["thrust_gain"] = gains.tolist()
    drawn["lag"] = float(mm.lag)
    speed = float(rng.uniform(0.0, mm.current_speed)) if mm.current_speed > 0 else 0.0
    heading = float(rng.uniform(-np.pi, np.pi))
    current = np.array([speed * np.cos(heading), speed * np.sin(heading), 0.0])
    drawn["current"] = current.tolist()
    p[layout.entry("environment.current").slice] = 0.0
    true = VehicleParams.from_vector(p, like=params)
    plant = Plant(
        true,
        current=current,
        thrust_gain=gains * np.asarray(params.thrust_gain, dtype=float),
        time_constant=mm.lag if mm.lag > 0 else None,
        disturbance=disturbance,
        dt=dt,
    )
    return plant, drawn
