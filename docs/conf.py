"""Sphinx configuration of the uv_casadi documentation.

Build (from the repository root, after ``pip install -e '.[docs]'``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

Before reading the sources this file writes two generated folders, both
ignored by git: ``docs/reference/`` (one page per public subpackage, listing
the names of its ``__all__``) and ``docs/notebooks/`` (copies of the
repository's ``notebooks/*.ipynb``, which myst-nb executes).
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(HERE / "_ext"))

from apiref import write_reference  # noqa: E402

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
suppress_warnings = ["toc.empty_glob"]  # and docs/_ext/apiref.py drops the message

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
nb_execution_mode = "auto"  # notebooks are committed without outputs: each one runs
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_in_temp = True
nb_merge_streams = True

write_reference(HERE / "reference")


def copy_notebooks() -> None:
    """Copy ``notebooks/*.ipynb`` to ``docs/notebooks/`` (only those that changed)."""
    target = HERE / "notebooks"
    target.mkdir(exist_ok=True)
    sources = sorted((ROOT / "notebooks").glob("*.ipynb"))
    for old in target.glob("*.ipynb"):
        if old.name not in {s.name for s in sources}:
            old.unlink()
    for source in sources:
        copy = target / source.name
        if not copy.exists() or copy.read_bytes() != source.read_bytes():
            shutil.copy2(source, copy)


copy_notebooks()

# Pages that other work adds (the index globs for them) may be linked before they land:
# a link to one of them that is not there yet stays plain text, not a broken reference.
LATER_PAGES = ("physics", "studies", "identification", "mpc", "figures")
nitpick_ignore = [
    ("myst", f"{page}.md") for page in LATER_PAGES if not (HERE / f"{page}.md").exists()
]
