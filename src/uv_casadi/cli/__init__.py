"""The ``uv-casadi`` command line: :func:`main` (returns the exit code) and :func:`run`.

Layout: :mod:`.parser` (every flag), one module per subcommand
(:mod:`.simulate`, :mod:`.cases`, :mod:`.linearize`, :mod:`.plan`,
:mod:`.params`), :mod:`.vehicle` (the model from the flags), :mod:`.output`
(files, their sidecars, the JSON object) and :mod:`.common` (errors and exit
codes, value parsing); :mod:`.main` runs them.
"""

from __future__ import annotations

from .main import main, run

__all__ = ["main", "run"]
