"""The API reference of uv_casadi, written from the packages' ``__all__``, and its links.

``write_reference(folder)`` writes one page per public module (every name of
its ``__all__``, each documented once, at the first module of the flow of
data that exports it) and an index.  The Sphinx extension (``setup``) then

* reads ``|x|`` in a docstring as the absolute value it means in this
  project's plain-text formulas, not as a reST substitution;
* resolves a cross-reference to a re-exported or a submodule path
  (``uv_casadi.simulate``, ``uv_casadi.ocp.corrector``) to the page that
  documents it, and one to a name of the code that is not public (a private
  helper, an instance attribute) to plain text.  A reference to a name that
  exists nowhere in the code stays a warning, and under ``-W`` fails the build.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import logging
import pkgutil
import re
import shutil
from pathlib import Path
from types import ModuleType
from typing import Any

PUBLIC = [
    "uv_casadi.model",
    "uv_casadi.simulation",
    "uv_casadi.analysis",
    "uv_casadi.ocp",
    "uv_casadi.closedloop",
    "uv_casadi.control",
    "uv_casadi.studies",
    "uv_casadi.identification",
    "uv_casadi.plotting",
    "uv_casadi.errors",
    "uv_casadi.files",
    "uv_casadi.validation",
    "uv_casadi.caching",
    "uv_casadi.cli",
]
"""The public modules in the order of the flow of data; those not (yet) there are skipped."""


@functools.cache
def public_modules() -> tuple[ModuleType, ...]:
    """The public modules that exist: those of PUBLIC, then any other public subpackage."""
    import uv_casadi

    found = []
    for name in PUBLIC:
        try:
            found.append(importlib.import_module(name))
        except ModuleNotFoundError as exc:
            if exc.name != name:  # the module is there, one of its imports is not
                raise
    for info in pkgutil.iter_modules(uv_casadi.__path__, "uv_casadi."):
        short = info.name.rpartition(".")[2]
        if info.ispkg and not short.startswith("_") and info.name not in PUBLIC:
            found.append(importlib.import_module(info.name))
    return tuple(found)


def is_data(obj: Any) -> bool:
    """A constant, not a class, routine or module."""
    return not (inspect.isclass(obj) or inspect.isroutine(obj) or inspect.ismodule(obj))


@functools.cache
def homes() -> dict[int, str]:
    """id of every public class or function -> its documented full name.

    The first module of the flow of data that exports a name documents it;
    an exception or warning of ``uv_casadi.errors`` is documented there.
    """
    home: dict[int, str] = {}
    # the exceptions and warnings at uv_casadi.errors, wherever else they are exported
    errors_first = sorted(public_modules(), key=lambda m: m.__name__ != "uv_casadi.errors")
    for module in errors_first:
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if not is_data(obj):
                home.setdefault(id(obj), f"{module.__name__}.{name}")
    return home


def data_home(name: str, obj: Any) -> str | None:
    """The documented full name of a public constant ``name`` holding ``obj``."""
    for module in public_modules():
        if name in getattr(module, "__all__", []) and getattr(module, name) is obj:
            return f"{module.__name__}.{name}"
    return None


def _data_docs(module: ModuleType) -> dict[str, str]:
    """Attribute docstrings (``NAME = ...`` then a string) of a module and its submodules."""
    from sphinx.pycode import ModuleAnalyzer

    names = [module.__name__]
    if hasattr(module, "__path__"):
        walk = pkgutil.walk_packages(module.__path__, module.__name__ + ".")
        names += [i.name for i in walk if not i.name.endswith("__main__")]
    docs: dict[str, str] = {}
    for modname in names:
        try:
            attr_docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:
            continue
        for (scope, attr), lines in attr_docs.items():
            if scope == "" and attr not in docs:
                docs[attr] = "\n".join(lines).strip()
    return docs


def _heading(text: str, char: str = "=") -> str:
    return f"{text}\n{char * len(text)}\n\n"


def write_reference(folder: Path) -> None:
    """Write ``folder/<module>.rst`` for every public module, and ``folder/index.rst``."""
    import uv_casadi

    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    home = homes()
    pages = []
    for module in public_modules():
        page = module.__name__
        pages.append(page)
        own, elsewhere, data = [], [], []
        for name in sorted(getattr(module, "__all__", []), key=str.lower):
            obj = getattr(module, name)
            if is_data(obj):
                data.append(name)
            elif home[id(obj)] == f"{page}.{name}":
                own.append(name)
            else:
                elsewhere.append(home[id(obj)])
        text = [_heading(f"``{page}``"), f".. automodule:: {page}\n   :no-members:\n\n"]
        text.append(f".. currentmodule:: {page}\n\n")
        groups: dict[str, list[str]] = {"Classes": [], "Exceptions and warnings": []}
        groups["Functions"] = []
        for name in own:
            obj = getattr(module, name)
            if inspect.isclass(obj) and issubclass(obj, BaseException):
                groups["Exceptions and warnings"].append(name)
            else:
                groups["Classes" if inspect.isclass(obj) else "Functions"].append(name)
        for title, names in groups.items():
            if names:
                text.append(_heading(title, "-"))
                text.append(".. autosummary::\n   :toctree: generated/\n\n")
                text.extend(f"   {name}\n" for name in names)
                text.append("\n")
        if data:
            docs = _data_docs(module)
            text.append(_heading("Constants", "-"))
            for name in data:
                value = repr(getattr(module, name))
                text.append(f".. py:data:: {name}\n")
                if len(value) <= 70 and "\n" not in value and not value.startswith("<"):
                    text.append(f"   :value: {value}\n")
                text.append("\n")
                doc = docs.get(name, "").splitlines()
                escape_bars(None, "data", name, None, None, doc)
                text.extend(f"   {line}\n" if line else "\n" for line in doc)
                text.append("\n")
        if elsewhere:
            text.append(_heading("Also exported here", "-"))
            text.extend(f"- :py:obj:`{full}`\n" for full in elsewhere)
            text.append("\n")
        (folder / f"{page}.rst").write_text("".join(text))

    links = []
    for name in uv_casadi.__all__:
        obj = getattr(uv_casadi, name)
        if name != "__version__":
            links.append(f":py:obj:`~{data_home(name, obj) if is_data(obj) else home[id(obj)]}`")
    index = [
        _heading("API reference"),
        ".. automodule:: uv_casadi\n   :no-members:\n\n",
        "Every public name is on the page of the module that documents it: the names\n"
        "of each subpackage's ``__all__``. The package itself re-exports the everyday\n"
        "ones, ",
        ", ".join(links),
        ", and its version:\n\n.. py:data:: uv_casadi.__version__\n\n"
        "   The installed version (a string).\n\n",
        ".. toctree::\n   :maxdepth: 1\n\n",
    ]
    index.extend(f"   {page}\n" for page in pages)
    (folder / "index.rst").write_text("".join(index))


# --------------------------------------------------------------------------------------
# |x| in docstrings


_ABS = re.compile(r"(?<![\w|\\`])\|(?=[^\s|])([^|\n`]*?[^\s|\\])\|(?![\w|`])")


def escape_bars(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """``|u|`` is an absolute value in these docstrings: escape it for reST."""
    in_literal = False
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.endswith("::"):
            in_literal = True
            indent = len(line) - len(line.lstrip())
            continue
        if in_literal:
            if stripped and len(line) - len(line.lstrip()) <= indent:
                in_literal = False
            else:
                continue
        lines[i] = _ABS.sub(r"\\|\1\\|", line)


# --------------------------------------------------------------------------------------
# references


def _import_path(full: str) -> tuple[Any, Any, str] | None:
    """(object, its parent, last name) for a dotted path of the code, or None.

    A name that a class declares (a dataclass field, an annotation, an instance
    attribute named in its numpydoc Attributes section or assigned in its
    source) counts as there, with ``object`` None.
    """
    parts = full.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        except Exception:
            return None
        parent: Any = None
        for k, attr in enumerate(parts[cut:]):
            parent = obj
            try:
                obj = getattr(obj, attr)
            except AttributeError:
                last = k == len(parts[cut:]) - 1
                if last and inspect.isclass(parent) and _declares(parent, attr):
                    return None, parent, attr
                return None
        return obj, parent, parts[-1]
    return None


def _declares(cls: type, attr: str) -> bool:
    for klass in inspect.getmro(cls):
        if attr in getattr(klass, "__annotations__", {}) or attr in getattr(
            klass, "__dataclass_fields__", {}
        ):
            return True
        doc = klass.__doc__ or ""
        if re.search(rf"^\s*{re.escape(attr)}\s*:", doc, flags=re.M):
            return True
        try:
            source = inspect.getsource(klass)
        except (OSError, TypeError):
            continue
        if re.search(rf"\bself\.{re.escape(attr)}\s*(:[^=\n]*)?=", source):
            return True
    return False


def _documented(found: tuple[Any, Any, str]) -> tuple[str, str] | None:
    """(documented full name, role) of what a path found, or None when it is not public."""
    obj, parent, name = found
    home = homes()
    if obj is not None and inspect.ismodule(obj):
        pages = {m.__name__ for m in public_modules()} | {"uv_casadi"}
        modname = obj.__name__
        while modname and modname not in pages:
            modname = modname.rpartition(".")[0]
        return (modname, "mod") if modname else None
    if obj is not None and id(obj) in home:
        return home[id(obj)], "obj"
    if inspect.isclass(parent) and id(parent) in home:
        return f"{home[id(parent)]}.{name}", "obj"
    if obj is not None and is_data(obj) and inspect.ismodule(parent):
        where = data_home(name, obj)
        return (where, "data") if where else None
    return None


@functools.cache
def _submodule_scopes(modname: str, name: str) -> list[str]:
    try:
        package = importlib.import_module(modname)
    except Exception:
        return []
    if not hasattr(package, "__path__"):
        return []
    scopes = []
    for info in pkgutil.walk_packages(package.__path__, modname + "."):
        if info.name.endswith("__main__"):
            continue  # it would run the command line
        try:
            module = importlib.import_module(info.name)
        except Exception:
            continue
        if name in vars(module):
            scopes.append(info.name + ".")
    return scopes


@functools.cache
def _short_names() -> dict[str, set[str]]:
    names: dict[str, set[str]] = {}
    for module in public_modules():
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            where = data_home(name, obj) if is_data(obj) else homes()[id(obj)]
            if where:
                names.setdefault(name, set()).add(where)
    return names


def resolve(app: Any, env: Any, node: Any, contnode: Any) -> Any:
    """Resolve a py reference Sphinx did not find, or leave the warning."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip(".~")
    modname, clsname = node.get("py:module"), node.get("py:class")
    scopes = []
    if modname and clsname:
        scopes.append(f"{modname}.{clsname}.")
    if modname:
        scopes.append(f"{modname}.")
        parent = modname.rpartition(".")[0]
        if parent:
            scopes.append(f"{parent}.")
    # the object whose docstring holds the reference, as the location names it
    where = re.search(r"docstring of ([\w.]+)", str(node.source or ""))
    if where:
        parts = where.group(1).split(".")
        scopes += [".".join(parts[:k]) + "." for k in range(len(parts), 0, -1)]
        holder = _import_path(where.group(1))
        defined_in = getattr(holder[0], "__module__", None) if holder else None
        if isinstance(defined_in, str):
            scopes.append(defined_in + ".")
    # the submodules of the current package, for a name one of them defines
    if modname and "." not in target:
        scopes += _submodule_scopes(modname, target)
    scopes.append("")
    for scope in dict.fromkeys(scopes):
        found = _import_path(scope + target)
        if found is None:
            continue
        documented = _documented(found)
        if documented is not None:
            hit = _xref(app, env, node, contnode, *documented)
            if hit is not None:
                return hit
        return contnode  # in the code, not public: plain text
    first, _, rest = target.partition(".")
    wheres = _short_names().get(first, set())
    if len(wheres) == 1:
        full = next(iter(wheres)) + (f".{rest}" if rest else "")
        return _xref(app, env, node, contnode, full, "obj") or (
            contnode if _import_path(full) else None
        )
    return None


def _xref(app: Any, env: Any, node: Any, contnode: Any, target: str, role: str) -> Any:
    domain = env.get_domain("py")
    for reftype in dict.fromkeys((node["reftype"], role, "obj")):
        hit = domain.resolve_xref(env, node["refdoc"], app.builder, reftype, target, node, contnode)
        if hit is not None:
            return hit
    return None


class _EmptyGlob(logging.Filter):
    """Drop "toctree glob pattern ... didn't match": pages that may land later are globbed."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "didn't match any documents" not in record.getMessage()


def skip_foreign(app: Any, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """Skip members made by another package (matplotlib's generated ``Artist.set``, ...)."""
    module = getattr(obj, "__module__", None)
    if inspect.isroutine(obj) and isinstance(module, str) and not module.startswith("uv_casadi"):
        return True
    return None


def setup(app: Any) -> dict[str, Any]:
    app.connect("autodoc-skip-member", skip_foreign)
    logging.getLogger("sphinx.sphinx.directives.other").addFilter(_EmptyGlob())
    app.connect("autodoc-process-docstring", escape_bars, priority=100)
    app.connect("missing-reference", resolve)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
