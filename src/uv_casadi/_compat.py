"""Old module paths (``uv_casadi.linearize``, ...), kept for one release with a warning.

Version 0.2 moved the modules into subpackages (model, simulation, analysis,
ocp, cli).  Importing an old path returns the new module and warns with a
:class:`DeprecationWarning` naming the new one; version 0.3 drops them.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from collections.abc import Sequence

MOVED: dict[str, str] = {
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
"""Old submodule name -> its new path below ``uv_casadi``."""

_PACKAGE = __name__.rpartition(".")[0]


class _Alias(importlib.abc.Loader):
    def __init__(self, old: str, new: str) -> None:
        self.old, self.new = old, new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        warnings.warn(
            f"{self.old} moved to {self.new}; the old name will be removed in uv_casadi 0.3",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.new)

    def exec_module(self, module: types.ModuleType) -> None:
        """The new module is already executed."""


class _MovedModules(importlib.abc.MetaPathFinder):
    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: types.ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        parent, _, child = fullname.rpartition(".")
        if parent != _PACKAGE or child not in MOVED:
            return None
        new = f"{_PACKAGE}.{MOVED[child]}"
        return importlib.util.spec_from_loader(fullname, _Alias(fullname, new))


def install() -> None:
    """Put the finder of old module paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
        sys.meta_path.append(_MovedModules())
