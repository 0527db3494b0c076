"""The vehicle from the command line: ``--params``, ``--current``, ``--model``/``--terms``.

Every command that builds a model builds it here, and names the flags of the
model's arguments with :func:`model_flags`.  A parameter file's errors all
concern ``--params`` (they name the file's key: ``[rigid_body].mass``).
"""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import InputError
from .common import UsageError, floats, usage_error

__all__ = ["model_flags", "model_from_args", "params_from_args"]

PARAMS_FLAGS = {"path": "--params"}
""":func:`~uv_casadi.model.paramfile.load_params`'s argument; its keys are ``--params`` too."""


def model_flags(args: argparse.Namespace) -> dict[str, str]:
    """:func:`~uv_casadi.model.vehicle.build_model`'s arguments -> the flags that set them."""
    terms = "--terms" if getattr(args, "terms", None) is not None else "--model"
    return {"terms": terms, "kinematics": "--kinematics"}


def params_from_args(args: argparse.Namespace) -> Any:
    """The vehicle's parameters: ``--params FILE`` or the paper's, with ``--current``.

    Returns
    -------
    VehicleParams

    Raises
    ------
    UsageError
        Naming ``--params`` (and the file's key) or ``--current``.
    """
    from ..model.paramfile import load_params
    from ..model.params import VehicleParams

    params = VehicleParams()
    if getattr(args, "params", None):
        try:
            params = load_params(args.params)
        except InputError as exc:
            raise usage_error(exc, PARAMS_FLAGS, fallback="--params") from None
    if getattr(args, "current", None):
        current = floats("--current", args.current, 3, " (m/s)")
        try:
            params = params.replace(current=tuple(current))
        except InputError as exc:
            raise usage_error(exc, {}, fallback="--current") from None
    return params


def model_from_args(args: argparse.Namespace, terms: Any = None, params: Any = None) -> Any:
    """The model of ``--model`` (or ``--terms``), ``--kinematics``, ``--params``, ``--current``.

    Parameters
    ----------
    args : argparse.Namespace
    terms : str, optional
        A preset instead of ``args.model``/``args.terms`` (``cases`` runs several).
    params : VehicleParams, optional
        Instead of :func:`params_from_args` (read once for several models).

    Returns
    -------
    VehicleModel

    Raises
    ------
    UsageError
        On an empty ``--terms``, or ``--current`` for a model without the
        current term; :func:`~uv_casadi.model.vehicle.build_model` raises
        :class:`~uv_casadi.errors.InputError` on an unknown preset, term or
        kinematics (named by :func:`model_flags`).
    """
    from ..model.vehicle import build_model

    if terms is None:
        terms = args.model
        if getattr(args, "terms", None) is not None:
            terms = [t.strip() for t in args.terms.split(",") if t.strip()]
            if not terms:
                raise UsageError.for_flag("--terms", "expected at least one term name")
    if params is None:
        params = params_from_args(args)
    model = build_model(params, terms=terms, kinematics=args.kinematics)
    if getattr(args, "current", None) and "current" not in model.terms:
        raise UsageError.for_flag(
            "--current",
            f"the {model.name} model has no current term; use --model full or add current "
            "to --terms",
        )
    return model
