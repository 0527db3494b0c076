"""Old module paths (version 0.1's flat layout): they warn and are the very new modules.

The imports run in one fresh interpreter, where no old path has been imported
yet (an import that is already done does not warn again), started in the
background when this file is collected.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from uv_casadi import _compat  # the module under test: its table of moved modules

# version 0.1's module -> where version 0.2 put it (the contract, written out)
OLD_TO_NEW = {
    "params": "model.params",
    "paramfile": "model.paramfile",
    "hydrodynamics": "model.hydrodynamics",
    "kinematics": "model.kinematics",
    "integrators": "simulation.integrators",
    "compiled": "simulation.compiled",
    "results": "simulation.results",
    "linearize": "analysis.linearisation",
    "trim": "analysis.trim",
    "autopilot": "analysis.autopilot",
    "corrector": "ocp.corrector",
}

PROBE = r"""
import importlib, json, sys, warnings
import uv_casadi

old_to_new = json.loads(sys.argv[1])
report = {}
for old, new in old_to_new.items():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(f"uv_casadi.{old}")
    report[old] = {
        "same": module is importlib.import_module(f"uv_casadi.{new}"),
        "name": module.__name__,
        "warnings": [
            [w.category.__name__, str(w.message)]
            for w in caught if f"uv_casadi.{old}" in str(w.message)  # ours, not third parties'
        ],
    }
# the statement forms resolve through the same finder
import uv_casadi.linearize as by_import
from uv_casadi import trim as by_from
from uv_casadi.analysis import linearisation, trim
report["statements"] = by_import is linearisation and by_from is trim
try:
    importlib.import_module("uv_casadi.no_such_module")
    report["unknown"] = "imported"
except ModuleNotFoundError:
    report["unknown"] = "ModuleNotFoundError"
print(json.dumps(report))
"""


# Started when pytest imports this file (collection), so the interpreter, which must import
# every new module (python-control among them, ~1 s), runs beside the other tests; the
# fixture only collects its answer.
_PROBE = subprocess.Popen(
    [sys.executable, "-c", PROBE, json.dumps(OLD_TO_NEW)],
    stdout=subprocess.PIPE,
    stderr=subprocess.PIPE,
    text=True,
)


@pytest.fixture(scope="module")
def report() -> dict[str, object]:
    out, err = _PROBE.communicate(timeout=120)
    assert _PROBE.returncode == 0, err
    result: dict[str, object] = json.loads(out)
    return result


def test_every_moved_module_is_listed() -> None:
    assert _compat.MOVED == OLD_TO_NEW


@pytest.mark.parametrize("old", list(OLD_TO_NEW))
def test_old_path_warns_and_is_the_new_module(report: dict[str, object], old: str) -> None:
    entry = report[old]
    assert isinstance(entry, dict)
    new = f"uv_casadi.{OLD_TO_NEW[old]}"
    assert entry["same"] is True and entry["name"] == new
    warned = entry["warnings"]
    assert len(warned) == 1, warned  # one warning, at the first import only
    category, message = warned[0]
    assert category == "DeprecationWarning"
    assert f"uv_casadi.{old} moved to {new}" in message and "0.3" in message


def test_import_statements_and_unknown_names(report: dict[str, object]) -> None:
    assert report["statements"] is True
    assert report["unknown"] == "ModuleNotFoundError"  # the finder claims old names only
