"""The bounded cache: least recently used out, a build per miss only."""

from __future__ import annotations

import pytest

from uv_casadi.caching import BoundedCache


def test_least_recently_used_goes_first_and_hits_do_not_build() -> None:
    cache: BoundedCache[int] = BoundedCache(2)
    builds: list[str] = []

    def build(key: str) -> int:
        builds.append(key)
        return len(builds)

    assert cache.get("a", lambda: build("a")) == 1
    assert cache.get("b", lambda: build("b")) == 2
    assert cache.get("a", lambda: build("a")) == 1  # a hit: no build, "a" is now the newest
    assert cache.get("c", lambda: build("c")) == 3  # evicts "b", the least recently used
    assert builds == ["a", "b", "c"]
    assert "a" in cache and "c" in cache and "b" not in cache
    assert len(cache) == 2
    cache.clear()
    assert len(cache) == 0


def test_a_cache_needs_room_for_one() -> None:
    with pytest.raises(ValueError, match="maxsize"):
        BoundedCache(0)
