"""The ``uv-casadi`` command line: :func:`main` (returns the exit code) and :func:`run`.

Layout: :mod:`.parser` (every flag), one module per subcommand
(:mod:`.simulate`, :mod:`.cases`, :mod:`.linearize`, :mod:`.plan`,
:mod:`.params`), :mod:`.vehicle` (the model from the flags), :mod:`.output`
(files, their sidecars, the JSON object) and :mod:`.common` (errors and exit
codes, value parsing); :mod:`.app` runs them (:func:`main` and :func:`run` are
its, exported here: the console script is ``uv_casadi.cli:run``).
"""

from __future__ import annotations

from .app import main, run

__all__ = ["main", "run"]
