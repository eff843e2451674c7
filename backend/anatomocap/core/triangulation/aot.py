"""The strategic and all-camera kernels built ahead of time, so that a process that triangulates loads no
compiler.

numba's JIT costs every process ≈ 1 s before its first triangulation even with its on-disk cache (importing
numba 0.37 s, loading the cached kernels 0.70 s, most of it numba's target set-up; measured in
``anatomocap triangulate`` on a 2-core AMD EPYC). ``numba.pycc`` compiles the same ``_kernels.py`` functions
into a CPython extension that needs neither numba nor llvmlite at run time:

    python -c "from anatomocap.core.triangulation import aot; raise SystemExit(aot.main())"

(scripts/_venv.sh runs it; it needs a C compiler, and takes 10 to 20 s once).

The extension's name carries a key of what it was built from: the sources of the kernels (``_kernels.py``
and the modules it takes constants from, :data:`KERNEL_SOURCES`), numba's version, and this CPU's
instruction-set flags (it is compiled for this CPU, ``target_cpu = "host"``, as numba's JIT does).
:func:`load` takes the extension only when its key is the current one, else the JIT kernels, so an edited
kernel, another numba or another CPU never runs a stale build. Both compile the same code without fast-math,
so they give the same bits (tests/core/test_triangulation_aot.py). ``numba.pycc`` is pending deprecation
in numba; where it fails (no compiler, a numba without it) the build says so and the JIT kernels serve.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path
from types import ModuleType

_HERE = Path(__file__).parent

#: The files whose code the compiled kernels contain: ``_kernels.py`` and the modules it imports from.
KERNEL_SOURCES = ("_kernels.py", "weighted.py")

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
    """16 hex digits of SHA-256 over the kernels' sources, numba's version and the CPU's flags."""
    digest = hashlib.sha256()
    for name in KERNEL_SOURCES:
        digest.update((_HERE / name).read_bytes())
    digest.update(importlib.metadata.version("numba").encode())
    digest.update(_cpu_flags().encode())
    return digest.hexdigest()[:16]


def load() -> ModuleType:
    """The kernels: the ahead-of-time build when it is current, else ``_kernels`` (numba's JIT).

    Either has ``strategic_kernel`` and ``all_cameras_kernel`` with the same arguments.
    """
    try:
        return importlib.import_module(f"{__package__}.{PREFIX}{build_key()}")
    except ImportError:
        from anatomocap.core.triangulation import _kernels

        return _kernels


def is_built() -> bool:
    """True when the current build is present (:func:`load` would take it)."""
    return load().__name__.rsplit(".", 1)[-1].startswith(PREFIX)


def _signatures():
    """The argument types ``strategic.py`` passes the JIT kernels, read off a call on a tiny trial."""
    import numpy as np

    from anatomocap.core.triangulation import _kernels, strategic

    rng = np.random.default_rng(0)
    centers = rng.normal(0, 3, (4, 3))
    directions = rng.normal(0, 1, (4, 3, 2, 3))
    weights = rng.uniform(0.5, 1, (4, 3, 2))
    loaded = strategic._kernels
    strategic._kernels = _kernels
    try:
        strategic.triangulate_strategic(centers, directions, weights)
        strategic.triangulate_all_cameras(centers, directions, weights)
    finally:
        strategic._kernels = loaded
    (strategic_args,) = _kernels.strategic_kernel.signatures
    (all_cameras_args,) = _kernels.all_cameras_kernel.signatures
    return _kernels, strategic_args, all_cameras_args


def build(output_dir: Path = _HERE) -> Path:
    """Compile the kernels into ``output_dir`` under the current key (older builds there are removed).

    Returns:
        The extension's path.

    Raises:
        RuntimeError: the compile failed (the message names the cause, e.g. no C compiler).
    """
    from numba import types

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending deprecation
        from numba.pycc import CC

    kernels, strategic_args, all_cameras_args = _signatures()
    name = f"{PREFIX}{build_key()}"
    compiler = CC(name)
    compiler.target_cpu = "host"
    compiler.verbose = False
    strategic_kernel, all_cameras_kernel = kernels.strategic_kernel, kernels.all_cameras_kernel

    # thin exported wrappers: the kernels themselves are compiled with their own options (error_model="numpy")
    @compiler.export("strategic_kernel", types.int64(*strategic_args))
    def _strategic(centers, directions, weights, k, f_start, f_stop, limit2, multiplier2, min_rays, tables,
                   scratch, store, out):
        return strategic_kernel(centers, directions, weights, k, f_start, f_stop, limit2, multiplier2,
                                min_rays, tables, scratch, store, out)

    @compiler.export("all_cameras_kernel", types.none(*all_cameras_args))
    def _all_cameras(centers, directions, weights, f_start, f_stop, min_rays, out_points, out_mask, out_count,
                     out_distance):
        all_cameras_kernel(centers, directions, weights, f_start, f_stop, min_rays, out_points, out_mask,
                           out_count, out_distance)

    with tempfile.TemporaryDirectory(prefix="anatomocap-aot-") as scratch:
        compiler.output_dir = scratch
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                compiler.compile()
        except Exception as error:  # distutils' CompileError, LinkError, …: all end the build alike
            raise RuntimeError(f"the kernels could not be compiled ahead of time: {error}") from error
        (built,) = Path(scratch).glob(f"{name}.*")
        output_dir.mkdir(parents=True, exist_ok=True)
        for old in output_dir.glob(f"{PREFIX}*"):
            old.unlink(missing_ok=True)  # a process that loaded it keeps its mapping
        target = output_dir / built.name
        partial = output_dir / f".{built.name}.partial"  # another process never imports a half-copied file
        shutil.copyfile(built, partial)
        os.replace(partial, target)
    importlib.invalidate_caches()
    return target


def main() -> int:
    """Build when the current build is missing; exit status 1 (with the reason) when it cannot be built."""
    if is_built():
        print("anatomocap: the triangulation kernels' ahead-of-time build is current")
        return 0
    try:
        path = build()
    except RuntimeError as error:
        print(f"anatomocap: {error}; triangulation uses numba's JIT instead", file=sys.stderr)
        return 1
    print(f"anatomocap: built the triangulation kernels ahead of time: {path.name}")
    return 0
