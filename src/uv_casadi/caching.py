"""A bounded in-process cache for objects that are costly to build (rollouts, planners).

The package keeps two: :data:`uv_casadi.simulation.ROLLOUTS` (the rollouts
that :func:`~uv_casadi.simulate` builds) and :data:`uv_casadi.ocp.PLANNERS`
(the planners that :func:`~uv_casadi.ocp.plan` builds).  Each holds at most
``maxsize`` entries, least recently used first out, so a long session that
builds many models holds a bounded number of solvers.  Code that wants an
object kept builds it and holds it itself (``Planner(...)``,
``make_rollout(...)``).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["BoundedCache"]

T = TypeVar("T")


class BoundedCache(Generic[T]):
    """A least-recently-used cache of at most ``maxsize`` entries.

    Parameters
    ----------
    maxsize : int
        Number of entries kept (at least 1).

    Notes
    -----
    Keys that name a model use ``id(model)``; every cached value holds its
    model, so the id cannot be reused by another model while the entry lives.
    """

    def __init__(self, maxsize: int) -> None:
        if maxsize < 1:
            raise ValueError(f"maxsize must be at least 1, got {maxsize}")
        self.maxsize = maxsize
        self._entries: OrderedDict[Hashable, T] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, build: Callable[[], T]) -> T:
        """The value for ``key``, built by ``build()`` on a miss."""
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                return self._entries[key]
        value = build()
        with self._lock:
            self._entries[key] = value
            self._entries.move_to_end(key)
            while len(self._entries) > self.maxsize:
                self._entries.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: object) -> bool:
        return key in self._entries

    def clear(self) -> None:
        """Drop every entry."""
        with self._lock:
            self._entries.clear()
