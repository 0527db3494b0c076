"""A CasADi Function called many times from Python: compiled C through ctypes, or interpreted.

The estimator calls its prediction (an RK4 step and its exact Jacobian) a
few times per control period, and each call of a CasADi Function from
Python costs tens of microseconds of argument conversion before any
arithmetic.  :class:`FunctionKernel` generates the Function's C code once,
compiles it through :func:`uv_casadi.simulation.compiled.build_library`
(cached on disk by the hash of the source, so a machine with a warm cache
needs no compiler) and calls it through ctypes on preallocated numpy
buffers.  Where no compiler works it warns (:class:`~uv_casadi.errors.CompilerWarning`)
and calls the interpreted Function instead: the same numbers, slower.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import warnings
from typing import Any

import casadi as ca
import numpy as np

from ..caching import BoundedCache
from ..errors import CompilationError, CompilerWarning

__all__ = ["FunctionKernel", "compile_disabled", "load_library"]

_CFLAGS = ("-O1", "-fPIC", "-shared", "-fno-fast-math", "-ffp-contract=off")
"""-O1: an RK4 step and its Jacobian make half a megabyte of C; -O1 compiles it in a
third of the time of -O2, and runs as fast."""
_LIBRARIES: BoundedCache[Any] = BoundedCache(32)


def compile_disabled() -> bool:
    """The environment variable ``UV_CASADI_NO_COMPILE`` is set (as for the rollouts)."""
    return os.environ.get("UV_CASADI_NO_COMPILE", "").strip() not in ("", "0")


class FunctionKernel:
    """Evaluate a dense CasADi Function on numpy arrays, compiled where possible.

    Parameters
    ----------
    function : casadi.Function
        Dense inputs and outputs (column vectors or matrices), no free symbols.
    compiled : bool or None, optional
        ``True``: compile (warn and interpret when no compiler works);
        ``False``: interpret; ``None`` (default): compile unless
        ``UV_CASADI_NO_COMPILE`` is set.

    Notes
    -----
    :meth:`__call__` returns views of buffers that the next call overwrites:
    copy what is kept.  Matrix outputs come back as (rows, columns) arrays.
    """

    def __init__(self, function: ca.Function, compiled: bool | None = None) -> None:
        for i in range(function.n_out()):
            if not function.sparsity_out(i).is_dense():
                raise ValueError(f"{function.name()}: output {i} must be dense (ca.densify it)")
        self.function = function
        self._shapes_out = [
            (function.size1_out(i), function.size2_out(i)) for i in range(function.n_out())
        ]
        self._sizes_in = [function.numel_in(i) for i in range(function.n_in())]
        want = (not compile_disabled()) if compiled is None else bool(compiled)
        self._c: Any = None
        if want:
            try:
                self._c = _load(function)
            except CompilationError as exc:
                warnings.warn(
                    f"no C compiler could build {function.name()} ({exc}); "
                    "using the interpreted CasADi function",
                    CompilerWarning,
                    stacklevel=2,
                )
        if self._c is not None:
            sizes = self._c[2]
            n_arg, n_res, n_iw, n_w = sizes
            self._in = [np.zeros(n) for n in self._sizes_in]
            self._out = [np.zeros(r * c) for r, c in self._shapes_out]
            dbl_p = ctypes.POINTER(ctypes.c_double)
            self._arg = (dbl_p * max(n_arg, len(self._in)))(
                *[a.ctypes.data_as(dbl_p) for a in self._in]
            )
            self._res = (dbl_p * max(n_res, len(self._out)))(
                *[r.ctypes.data_as(dbl_p) for r in self._out]
            )
            self._iw = (ctypes.c_longlong * max(n_iw, 1))()
            self._w = (ctypes.c_double * max(n_w, 1))()
            self._views = [
                out.reshape(c, r).T if c > 1 else out
                for out, (r, c) in zip(self._out, self._shapes_out, strict=True)
            ]

    @property
    def is_compiled(self) -> bool:
        """Whether the compiled C code is in use."""
        return self._c is not None

    def __call__(self, *inputs: Any) -> list[np.ndarray]:
        """The Function's outputs for numeric inputs (numbers or arrays of the input sizes)."""
        if self._c is None:
            result = self.function.call([ca.DM(np.asarray(v, dtype=float)) for v in inputs])
            return [
                np.asarray(out).reshape(shape) if shape[1] > 1 else np.asarray(out).reshape(-1)
                for out, shape in zip(result, self._shapes_out, strict=True)
            ]
        for buf, value in zip(self._in, inputs, strict=True):
            if type(value) is float or (
                type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 1
            ):  # the closed loop's inputs: no conversion needed
                buf[:] = value
            else:
                buf[:] = np.asarray(value, dtype=float).reshape(-1, order="F")
        _, fn, _ = self._c
        if fn(self._arg, self._res, self._iw, self._w, 0):
            raise RuntimeError(f"compiled {self.function.name()}: evaluation failed")
        return self._views


def _load(function: ca.Function) -> Any:
    """(library, entry point, work sizes) of a Function, compiled once per process and source."""
    lib, sizes = load_library([function], f"uv_{function.name()}")
    return lib, getattr(lib, function.name()), sizes[function.name()]


def load_library(
    functions: list[ca.Function],
    stem: str,
    extra_source: str = "",
    cflags: tuple[str, ...] = _CFLAGS,
) -> tuple[Any, dict[str, tuple[int, int, int, int]]]:
    """Generate the C code of ``functions`` (and ``extra_source`` after it), compile, load.

    Returns the loaded library and, by function name, its work sizes
    ``(n_arg, n_res, n_iw, n_w)`` (what ``<name>_work`` reports).  Compiled
    once per process and source, and cached on disk by
    :func:`uv_casadi.simulation.compiled.build_library`.  ``extra_source``
    is C that may call the functions by name (a loop over them, say);
    ``cflags`` the compiler's flags.

    Raises
    ------
    CompilationError
        When no compiler works or the library cannot be loaded.
    """
    from ..simulation.compiled import build_library

    gen = ca.CodeGenerator(stem, {"with_header": False, "casadi_real": "double"})
    for function in functions:
        gen.add(function)
    source = str(gen.dump()) + extra_source
    names = [f.name() for f in functions]

    def build() -> Any:
        path = build_library(source, stem, cflags)
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise CompilationError(f"cannot load {path}: {exc}") from exc
        sizes: dict[str, tuple[int, int, int, int]] = {}
        for name in names:
            fn = getattr(lib, name)
            fn.restype = ctypes.c_int
            work = getattr(lib, f"{name}_work")
            work.restype = ctypes.c_int
            out = [ctypes.c_longlong() for _ in range(4)]
            work(*[ctypes.byref(v) for v in out])
            n_arg, n_res, n_iw, n_w = (int(v.value) for v in out)
            sizes[name] = (n_arg, n_res, n_iw, n_w)
        return lib, sizes

    key = hashlib.sha256("\0".join([source, *cflags]).encode()).hexdigest()
    return _LIBRARIES.get(key, build)
