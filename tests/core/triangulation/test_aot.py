"""The kernels built ahead of time: current in this checkout, the same bits as numba's JIT, and never taken
when stale."""

import ast
import shutil
import threading
import time
from types import ModuleType, SimpleNamespace

import numpy as np
import pytest

from anatomocap.core.triangulation import aot, strategic, temporal
from anatomocap.core.triangulation.config import StrategicConfig
from tests.core.triangulation.test_strategic import messy_scene


def test_the_build_is_current_and_serves_triangulation():
    """scripts/_venv.sh builds it; a missing or stale build would silently cost every process numba's start."""
    assert aot.is_built(), "no current ahead-of-time build: run scripts/_venv.sh (it needs a C compiler)"
    loaded = strategic.compiled_kernels()
    assert isinstance(loaded, ModuleType) and loaded.__name__.endswith(aot.PREFIX + aot.build_key())
    assert all(callable(getattr(loaded, kernel)) for kernels in aot.EXPORTS.values() for kernel in kernels)


def _every_method(centers, directions, weights, config):
    return (strategic.triangulate_strategic(centers, directions, weights, config),
            strategic.triangulate_all_cameras(centers, directions, weights, config),
            temporal.triangulate_temporal(centers, directions, weights, config, frame_rate=50.0))


@pytest.mark.parametrize(("seed", "n_cameras", "config"),
                         [(0, 6, StrategicConfig()), (4, 8, StrategicConfig()),
                          (7, 5, StrategicConfig(acceptance_limit_m=0.02, two_ray_multiplier=3.0, min_rays=3,
                                                 chunk_frames=7))])
def test_the_build_gives_the_same_bits_as_the_jit(monkeypatch, seed, n_cameras, config):
    rng = np.random.default_rng(seed)
    centers, directions, weights = messy_scene(rng, n_cameras, 60, 3)
    results = []
    for kernels in (aot.load(), aot.jit_kernels()):
        monkeypatch.setattr(strategic, "_kernels", kernels)
        results.append(_every_method(centers, directions, weights, config))
    assert isinstance(aot.load(), ModuleType)
    assert results[0][0].ray_count.any() and (results[0][0].ray_count == 0).any()
    assert results[0][2].filled.any()                                  # the temporal model bridged a gap
    for built, jit in zip(*results, strict=True):
        assert built.method == jit.method
        np.testing.assert_array_equal(built.camera_mask, jit.camera_mask)
        np.testing.assert_array_equal(built.points_world, jit.points_world)
        np.testing.assert_array_equal(built.max_ray_distance_m, jit.max_ray_distance_m)


@pytest.mark.parametrize("source", ["build", "jit"])
def test_the_kernels_let_other_threads_run(monkeypatch, source):
    """Threads triangulate side by side only if a kernel releases the GIL (the build compiles its exports with
    release_gil, the JIT kernels are nogil). One marker in one chunk is one long kernel call; a thread that
    notes the time every millisecond meanwhile would find a gap as long as that call if the GIL were held."""
    kernels = aot.load() if source == "build" else aot.jit_kernels()
    assert isinstance(kernels, ModuleType if source == "build" else SimpleNamespace)
    monkeypatch.setattr(strategic, "_kernels", kernels)
    centers, directions, weights = messy_scene(np.random.default_rng(3), 8, 120_000, 1)
    config = StrategicConfig(chunk_frames=120_000)
    strategic.triangulate_strategic(centers, directions[:, :50], weights[:, :50], config, threads=1)  # compiles
    call = {}

    def triangulate():
        start = time.perf_counter()
        strategic.triangulate_strategic(centers, directions, weights, config, threads=1)
        call["s"] = time.perf_counter() - start

    worker = threading.Thread(target=triangulate)
    stamps = [time.perf_counter()]
    worker.start()
    while worker.is_alive():
        time.sleep(0.001)                               # to wake up, this thread needs the GIL
        stamps.append(time.perf_counter())
    worker.join()
    gap = float(np.diff(stamps).max())
    assert call["s"] > 0.1                              # long enough that a held GIL would show
    assert gap < 0.5 * call["s"], f"another thread stood still {gap:.3f} s of a {call['s']:.3f} s call"


def test_an_edited_kernel_is_not_served_by_the_old_build(monkeypatch, tmp_path):
    """The key covers the kernels' sources: one byte more and the build is not taken (numba's JIT serves)."""
    for name in aot.KERNEL_SOURCES:
        shutil.copy(aot.PACKAGE_DIR / name, tmp_path / name)
    monkeypatch.setattr(aot, "PACKAGE_DIR", tmp_path)
    key = aot.build_key()
    assert aot.load().__name__.endswith(aot.PREFIX + key)     # same sources elsewhere: same key, same build
    with (tmp_path / "_temporal_kernels.py").open("a") as source:
        source.write("\n")
    assert aot.build_key() != key
    assert isinstance(aot.load(), SimpleNamespace)
    assert not aot.is_built()


def test_the_key_covers_every_module_the_kernels_take_code_from():
    """A constant from a module outside KERNEL_SOURCES would be compiled into the build unseen by the key."""
    assert {f"{name}.py" for name in aot.EXPORTS} <= set(aot.KERNEL_SOURCES)
    for name in aot.EXPORTS:
        tree = ast.parse((aot.PACKAGE_DIR / f"{name}.py").read_text())
        own = {node.module for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("anatomocap")}
        assert {module.rsplit(".", 1)[-1] + ".py" for module in own} <= set(aot.KERNEL_SOURCES)
        assert not [alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                    for alias in node.names if alias.name.startswith("anatomocap")]
