"""The compiled rollout and the disk cache of libraries (uv_casadi.simulation.compiled).

Every test puts the cache in a temporary folder, so nothing touches the user's
cache.  Two rollout libraries are compiled in all (about 0.3 s each); the other
builds are a few lines of C.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from uv_casadi import CacheWarning, CompilationError, UvCasadiError, VehicleModel, make_step
from uv_casadi.simulation import Rollout
from uv_casadi.simulation.compiled import (
    CFLAGS,
    CompiledRollout,
    build_library,
    cache_dir,
    compile_rollout,
)

AGREE_REL = 1e-12  # compiled C against the interpreted CasADi graph, relative to the largest value
NO_COMPILER = "/nonexistent/cc"
TINY_C = "int uv_answer(void) { return 42; }\n"
DT = 0.01


@dataclass(frozen=True)
class Built:
    """One rollout compiled into a private cache."""

    cache: Path
    model: VehicleModel
    kernel: CompiledRollout


@pytest.fixture(scope="module")
def built(
    tmp_path_factory: pytest.TempPathFactory, models: dict[tuple[str, str], VehicleModel]
) -> Built:
    cache = tmp_path_factory.mktemp("cache")
    model = models[("restoring", "quaternion")]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("UV_CASADI_CACHE_DIR", str(cache))
        kernel = compile_rollout(make_step(model), model.to_euler_state)
    return Built(cache, model, kernel)


def no_source() -> str:
    raise AssertionError("the source is generated on a miss only")


def libraries(folder: Path) -> list[str]:
    """Every file in the cache folder (a staged temporary file would show here too)."""
    return sorted(p.name for p in folder.iterdir())


def tumbling_start(model: VehicleModel) -> np.ndarray:
    return model.model_state(np.array([1, -2, 3, 0.2, 0.1, -0.4, 0.5, 0.1, 0.0, 0.2, 0.1, -0.3]))


def test_cache_dir_follows_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path / "mine"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("UV_CASADI_CACHE_DIR")
    assert cache_dir() == tmp_path / "xdg" / "uv_casadi"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "uv_casadi"
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", "")  # empty means unset
    assert cache_dir() == tmp_path / "home" / ".cache" / "uv_casadi"


def test_compiled_states_equal_the_interpreted_rollout(built: Built) -> None:
    model = built.model
    x0 = tumbling_start(model)
    thrust = np.random.default_rng(0).uniform(-20, 40, size=(800, 4))
    states, euler, n_done = built.kernel(x0, thrust, DT)
    ref = Rollout(model, compiled=False).run(x0, thrust, DT)
    assert n_done == len(thrust) and ref.finished
    assert states.shape == (801, model.n_states) and euler.shape == (801, 12)
    for got, want in ((states, ref.states), (euler, ref.euler_states)):
        scale = float(np.max(np.abs(want)))
        np.testing.assert_allclose(got, want, rtol=AGREE_REL, atol=AGREE_REL * scale)
    # the run moved: agreement is not that of two states at rest
    assert np.max(np.abs(euler[-1] - euler[0])) > 1.0


def test_one_library_serves_every_length_and_step(built: Built) -> None:
    """One C function for any N and dt: N = 0 gives the initial state alone."""
    model = built.model
    x0 = tumbling_start(model)
    states, euler, n_done = built.kernel(x0, np.zeros((0, 4)), DT)
    assert n_done == 0 and states.shape == (1, model.n_states)
    np.testing.assert_allclose(euler[0], model.euler_state(x0), rtol=AGREE_REL, atol=AGREE_REL)
    thrust = np.tile([14.0, 21.0, 33.0, 22.0], (40, 1))
    for dt in (0.005, 0.02):
        got = built.kernel(x0, thrust, dt)[1]
        want = Rollout(model, compiled=False).run(x0, thrust, dt).euler_states
        np.testing.assert_allclose(got, want, rtol=AGREE_REL, atol=AGREE_REL * np.abs(want).max())


def test_second_build_loads_from_the_cache_without_a_compiler(
    built: Built, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A new step Function of the same model hashes to the same library: no compilation."""
    before = libraries(built.cache)
    name = built.kernel.library.name
    assert before == [name, name + ".sha256"] and name.endswith(".so")
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(built.cache))
    monkeypatch.setenv("CC", NO_COMPILER)  # any compilation would now fail
    again = compile_rollout(make_step(built.model), built.model.to_euler_state)
    assert again.library == built.kernel.library
    assert libraries(built.cache) == before
    x0 = tumbling_start(built.model)
    thrust = np.tile([14.0, 21.0, 33.0, 22.0], (50, 1))
    np.testing.assert_array_equal(again(x0, thrust, DT)[0], built.kernel(x0, thrust, DT)[0])


def test_another_model_is_another_library(
    built: Built, models: dict[tuple[str, str], VehicleModel], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(built.cache))
    ideal = models[("ideal", "quaternion")]
    other = compile_rollout(make_step(ideal), ideal.to_euler_state)
    assert other.library != built.kernel.library
    assert other.library.parent == built.cache
    assert {built.kernel.library.name, other.library.name} <= set(libraries(built.cache))
    # and it is the other model's: pure surge from rest, u = F t / m exactly
    f = np.full(4, 5.0)
    _, euler, _ = other(ideal.model_state(np.zeros(12)), np.tile(f, (100, 1)), DT)
    u_closed = f.sum() / ideal.params.mass * DT * np.arange(101)
    np.testing.assert_allclose(euler[:, 6], u_closed, rtol=AGREE_REL, atol=AGREE_REL)


def test_cache_key_is_source_and_flags(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    first = build_library(TINY_C, "uv_tiny", CFLAGS)
    assert first.parent == tmp_path and first.name.startswith("uv_tiny_")
    assert ctypes.CDLL(str(first)).uv_answer() == 42  # a real shared library
    monkeypatch.setenv("CC", NO_COMPILER)
    assert build_library(TINY_C, "uv_tiny", CFLAGS) == first  # a hit: no compiler needed
    # a cheaper fingerprint stands for the source, which is then never generated
    monkeypatch.delenv("CC")
    by_print = build_library(lambda: TINY_C, "uv_tiny", CFLAGS, fingerprint="tiny v1")
    monkeypatch.setenv("CC", NO_COMPILER)
    assert build_library(no_source, "uv_tiny", CFLAGS, fingerprint="tiny v1") == by_print
    monkeypatch.delenv("CC")
    changed_source = build_library(TINY_C + "/* v2 */\n", "uv_tiny", CFLAGS)
    changed_flags = build_library(TINY_C, "uv_tiny", (*CFLAGS, "-DUV_OTHER"))
    names = {first, by_print, changed_source, changed_flags}
    assert len(names) == 4
    # nothing staged left over: each library and its digest
    assert libraries(tmp_path) == sorted(
        [p.name for p in names] + [p.name + ".sha256" for p in names]
    )


def test_broken_compiler_is_a_compilation_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", NO_COMPILER)
    with pytest.raises(CompilationError, match="could not run") as info:
        build_library(TINY_C + "/* broken cc */\n", "uv_tiny", CFLAGS)
    assert isinstance(info.value, UvCasadiError) and isinstance(info.value, RuntimeError)
    assert libraries(tmp_path) == []


def test_no_compiler_on_the_path_is_a_compilation_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder
    with pytest.raises(CompilationError, match="no C compiler"):
        build_library(TINY_C + "/* no cc */\n", "uv_tiny", CFLAGS)


def test_code_that_does_not_compile_is_a_compilation_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    with pytest.raises(CompilationError, match="failed"):
        build_library("int uv_broken(void) { return }\n", "uv_broken", CFLAGS)
    assert libraries(tmp_path) == []  # no library, no staged file


@pytest.mark.parametrize("bad_row", [0, 1, 7])
def test_loop_stops_at_the_first_non_finite_state(built: Built, bad_row: int) -> None:
    """Thrust row k overflows: the state after step k + 1 is the first non-finite one."""
    model = built.model
    x0 = tumbling_start(model)
    thrust = np.tile([14.0, 21.0, 33.0, 22.0], (20, 1))
    thrust[bad_row] = 1e308
    states, euler, n_done = built.kernel(x0, thrust, DT)
    assert n_done == bad_row
    assert np.all(np.isfinite(states[: n_done + 1])) and np.all(np.isfinite(euler[: n_done + 1]))
    assert not np.all(np.isfinite(states[n_done + 1]))  # written, not counted
    ref = Rollout(model, compiled=False).run(x0, thrust, DT)
    assert ref.n_done == n_done and not ref.finished
    scale = float(np.max(np.abs(ref.states)))
    np.testing.assert_allclose(states[: n_done + 1], ref.states,
                               rtol=AGREE_REL, atol=AGREE_REL * scale)  # fmt: skip


def test_nan_thrust_stops_the_loop(built: Built) -> None:
    thrust = np.zeros((10, 4))
    thrust[4, 2] = np.nan
    _, _, n_done = built.kernel(built.model.model_state(np.zeros(12)), thrust, DT)
    assert n_done == 4


def test_thrust_of_the_wrong_shape_is_refused(built: Built) -> None:
    with pytest.raises(ValueError, match=r"\(N, 4\)"):
        built.kernel(built.model.model_state(np.zeros(12)), np.zeros((5, 3)), DT)


@pytest.mark.parametrize("damage", ["truncated", "empty", "no digest", "garbage"])
def test_a_damaged_cache_entry_is_rebuilt_not_loaded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, damage: str
) -> None:
    """A truncated library would crash the loader (a bus error): the digest recorded beside
    it is checked first, and a damaged entry is built again with a CacheWarning."""
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    library = build_library(TINY_C, "uv_tiny", CFLAGS)
    digest = library.with_name(library.name + ".sha256")
    good = library.read_bytes()
    if damage == "truncated":
        library.write_bytes(good[: len(good) // 3])
    elif damage == "empty":
        library.write_bytes(b"")
    elif damage == "no digest":
        digest.unlink()
    else:
        library.write_bytes(b"\x7fELF" + bytes(len(good) - 4))
    with pytest.warns(CacheWarning, match="damaged"):
        again = build_library(TINY_C, "uv_tiny", CFLAGS)
    assert again == library and library.read_bytes() == good
    assert ctypes.CDLL(str(library)).uv_answer() == 42
    # and once rebuilt, it loads with no warning and no compiler
    monkeypatch.setenv("CC", NO_COMPILER)
    assert build_library(TINY_C, "uv_tiny", CFLAGS) == library


def test_a_damaged_entry_without_a_compiler_says_what_happened(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UV_CASADI_CACHE_DIR", str(tmp_path))
    library = build_library(TINY_C, "uv_tiny", CFLAGS)
    library.write_bytes(b"")
    monkeypatch.setenv("CC", NO_COMPILER)
    with pytest.warns(CacheWarning), pytest.raises(CompilationError, match="damaged"):
        build_library(TINY_C, "uv_tiny", CFLAGS)
    assert not library.exists()  # never loaded, and not left to crash the next run
