"""The triangulation kernels (strategic, all-camera, temporal) built ahead of time, so that a process that
triangulates loads no compiler.

numba's JIT costs every process ≈ 1 s before its first triangulation even with its on-disk cache (importing
numba 0.37 s, loading the cached kernels 0.70 s, most of it numba's target set-up; measured in
``anatomocap triangulate`` on a 2-core AMD EPYC). ``numba.pycc`` compiles the same ``_kernels.py`` and
``_temporal_kernels.py`` functions (:data:`EXPORTS`) into one CPython extension that needs neither numba nor
llvmlite at run time:

    python -m anatomocap.core.triangulation.aot_build

(scripts/_venv.sh runs it; it needs a C compiler, and takes 10 to 20 s once). The build lives in
``aot_build``, which runs the triangulation functions to learn the kernels' argument types; this module
only finds and loads a build, so the triangulation modules that load it import nothing of the build.

The extension's name carries a key of what it was built from: the sources of the kernels (their modules and
the modules they take constants from, :data:`KERNEL_SOURCES`), numba's version, and this CPU's
instruction-set flags (it is compiled for this CPU, ``target_cpu = "host"``, as numba's JIT does) and the
build's options (:data:`BUILD_OPTIONS`). Its functions release the GIL while they run, as the JIT kernels do
(``nogil=True``), so that threads triangulate markers side by side (``strategic.triangulate_strategic``):
pycc has no option for it, so the build compiles with numba's ``release_gil`` flag set.
:func:`load` takes the extension only when its key is the current one, else the JIT kernels, so an edited
kernel, another numba or another CPU never runs a stale build. Both compile the same code without fast-math,
so they give the same bits (tests/core/triangulation/test_aot.py). ``numba.pycc`` is pending deprecation
in numba; where it fails (no compiler, a numba without it) the build says so and the JIT kernels serve.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
from pathlib import Path
from types import ModuleType, SimpleNamespace

#: The folder of the kernels' sources and of the build.
PACKAGE_DIR = Path(__file__).parent

#: The kernels the build exports, by the module (of this package) that defines them.
EXPORTS = {"_kernels": ("strategic_kernel", "all_cameras_kernel"),
           "_temporal_kernels": ("gated_triangulation", "max_ray_distance", "robust_smooth_kernel")}

#: The files whose code the compiled kernels contain: the kernels' modules and the modules they import from.
KERNEL_SOURCES = ("_kernels.py", "_temporal_kernels.py", "weighted.py")

#: What the build sets beyond numba's defaults; part of the key, so a build made without them is rebuilt.
BUILD_OPTIONS = "release_gil"

#: The built extensions are named ``_kernels_aot_<key>`` (plus Python's extension suffix).
PREFIX = "_kernels_aot_"


def _cpu_flags() -> str:
    """The instruction-set flags of this machine's CPU (/proc/cpuinfo), or its architecture elsewhere."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.machine()


def build_key() -> str:
    """16 hex digits of SHA-256 over the kernels' sources, numba's version, the CPU's flags and the build's
    options."""
    digest = hashlib.sha256()
    for name in KERNEL_SOURCES:
        digest.update((PACKAGE_DIR / name).read_bytes())
    digest.update(importlib.metadata.version("numba").encode())
    digest.update(_cpu_flags().encode())
    digest.update(BUILD_OPTIONS.encode())
    return digest.hexdigest()[:16]


def jit_kernels() -> SimpleNamespace:
    """The kernels of :data:`EXPORTS` from numba's JIT (compiled, or loaded from its cache, at first call)."""
    modules = {name: importlib.import_module(f"{__package__}.{name}") for name in EXPORTS}
    return SimpleNamespace(**{kernel: getattr(modules[name], kernel)
                              for name, kernels in EXPORTS.items() for kernel in kernels})


def load() -> ModuleType | SimpleNamespace:
    """The kernels of :data:`EXPORTS`: the ahead-of-time build when it is current, else :func:`jit_kernels`
    (the same arguments either way)."""
    try:
        return importlib.import_module(f"{__package__}.{PREFIX}{build_key()}")
    except ImportError:
        return jit_kernels()


def is_built() -> bool:
    """True when the current build is present (:func:`load` would take it); loads neither it nor numba."""
    return importlib.util.find_spec(f"{__package__}.{PREFIX}{build_key()}") is not None
