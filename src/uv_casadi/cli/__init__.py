"""The ``uv-casadi`` command line: :func:`main` (returns the exit code) and :func:`run`."""

from __future__ import annotations

from .main import main, run

__all__ = ["main", "run"]
