"""Sphinx configuration of the uv_casadi documentation.

Build (from the repository root, after ``pip install -e '.[docs]'``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

Before reading the sources this file writes two generated folders, both
ignored by git: ``docs/reference/`` (one page per public subpackage, listing
the names of its ``__all__``) and ``docs/notebooks/`` (the repository's
``notebooks/*.ipynb``, executed by ``docs/_ext/nbexec.py``; myst-nb renders them).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(HERE / "_ext"))

from apiref import write_reference  # noqa: E402
from nbexec import execute_notebooks  # noqa: E402

import uv_casadi  # noqa: E402  (after the paths)

project = "uv_casadi"
author = "uv_casadi developers"
copyright = "uv_casadi developers"
release = version = uv_casadi.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
    "apiref",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "_templates", "**.ipynb_checkpoints", "README.md"]
templates_path = ["_templates"]
html_theme = "alabaster"
html_title = f"uv_casadi {release}"
html_static_path: list[str] = []
html_theme_options = {"description": "The four-thruster rudderless underwater drone in CasADi"}

# every cross-reference must resolve (a broken one fails the build under -W)
nitpicky = True
# no intersphinx (CI has no network): references into other packages are not checked
_EXTERNAL = r"(numpy|np|casadi|ca|control|scipy|matplotlib|pandas|xarray|dask|pyarrow)"
nitpick_ignore_regex = [
    (r"py:.*", _EXTERNAL + r"(\..*)?"),
    (r"py:.*", r"(collections\.abc|typing|pathlib|os|types|concurrent\.futures)\..*"),
    (r"py:.*", r"(Path|Any|Callable|Sequence|Mapping|Iterator|Iterable|ArrayLike|NDArray)"),
    (r"py:.*", r"uv_casadi\..*\.T"),  # the TypeVar of a generic base class
]
# pages of the project that other pages glob for may not exist yet
suppress_warnings = [
    "toc.empty_glob",  # (docs/_ext/apiref.py drops the message too)
    "mystnb.unknown_mime_type",  # interactive (plotly) outputs: their HTML or PNG is shown
]

# autodoc / autosummary / numpydoc
autosummary_generate = True
autosummary_ignore_module_all = False
autodoc_typehints = "none"  # the numpydoc sections give types, units and shapes
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# MyST and notebooks
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # docs/_ext/nbexec.py executes them, below
nb_merge_streams = True

write_reference(HERE / "reference")


# The notebooks, executed into docs/notebooks/ (each in its own process and kernel, two at
# a time; a copy whose source is unchanged is kept: delete docs/notebooks/ to re-run them all).
execute_notebooks(sorted((ROOT / "notebooks").glob("*.ipynb")), HERE / "notebooks")

# Pages that other work adds (the index globs for them) may be linked before they land:
# a link to one of them that is not there yet stays plain text, not a broken reference.
LATER_PAGES = ("physics", "studies", "identification", "mpc", "figures")
nitpick_ignore = [
    ("myst", f"{page}.md") for page in LATER_PAGES if not (HERE / f"{page}.md").exists()
]
