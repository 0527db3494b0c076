"""The model from the flags: --model/--terms, --kinematics, --params, --current."""

from __future__ import annotations

import argparse

import pytest

from uv_casadi.cli.common import UsageError
from uv_casadi.cli.vehicle import model_flags, model_from_args, params_from_args


def namespace(**values: object) -> argparse.Namespace:
    defaults: dict[str, object] = {
        "model": "restoring", "terms": None, "kinematics": "quaternion", "params": None,
        "current": None,
    }  # fmt: skip
    return argparse.Namespace(**{**defaults, **values})


def test_model_flags_name_what_was_typed() -> None:
    assert model_flags(namespace()) == {"terms": "--model", "kinematics": "--kinematics"}
    assert model_flags(namespace(terms="restoring"))["terms"] == "--terms"
    assert (
        model_flags(argparse.Namespace(model=["ideal"], kinematics="euler"))["terms"] == "--model"
    )


def test_terms_and_presets() -> None:
    assert model_from_args(namespace(terms="damping, restoring")).terms == ("restoring", "damping")
    assert model_from_args(namespace(), "ideal").terms == ()
    with pytest.raises(UsageError, match=r"^argument --terms: expected at least one term name$"):
        model_from_args(namespace(terms=" , "))


def test_current() -> None:
    params = params_from_args(namespace(current="-0.5,0.1,0"))
    assert params.current == (-0.5, 0.1, 0.0)
    model = model_from_args(namespace(model="full", current="0.5,0,0"))
    assert model.params.current == (0.5, 0.0, 0.0)
    with pytest.raises(
        UsageError, match=r"^argument --current: the restoring\S* model has no current"
    ):
        model_from_args(namespace(current="0.5,0,0"))
    with pytest.raises(UsageError, match=r"^argument --current: expected 3"):
        params_from_args(namespace(current="0.5,0"))
