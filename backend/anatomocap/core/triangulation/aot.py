"""The triangulation kernels (strategic, all-camera, temporal) built ahead of time, so that a process that
triangulates loads no compiler.

numba's JIT costs every process ≈ 1 s before its first triangulation even with its on-disk cache (importing
numba 0.37 s, loading the cached kernels 0.70 s, most of it numba's target set-up; measured in
``anatomocap triangulate`` on a 2-core AMD EPYC). ``numba.pycc`` compiles the same ``_kernels.py`` and
``_temporal_kernels.py`` functions (:data:`EXPORTS`) into one CPython extension that needs neither numba nor
llvmlite at run time:

    python -c "from anatomocap.core.triangulation import aot; raise SystemExit(aot.main())"

(scripts/_venv.sh runs it; it needs a C compiler, and takes 10 to 20 s once).

The extension's name carries a key of what it was built from: the sources of the kernels (their modules and
the modules they take constants from, :data:`KERNEL_SOURCES`), numba's version, and this CPU's
instruction-set flags (it is compiled for this CPU, ``target_cpu = "host"``, as numba's JIT does) and the
build's options (:data:`BUILD_OPTIONS`). Its functions release the GIL while they run, as the JIT kernels do
(``nogil=True``), so that threads triangulate markers side by side (``strategic.triangulate_strategic``):
pycc has no option for it, so the build compiles with numba's ``release_gil`` flag set.
:func:`load` takes the extension only when its key is the current one, else the JIT kernels, so an edited
kernel, another numba or another CPU never runs a stale build. Both compile the same code without fast-math,
so they give the same bits (tests/core/test_triangulation_aot.py). ``numba.pycc`` is pending deprecation
in numba; where it fails (no compiler, a numba without it) the build says so and the JIT kernels serve.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import inspect
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path
from types import ModuleType, SimpleNamespace

_HERE = Path(__file__).parent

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
        digest.update((_HERE / name).read_bytes())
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


def _signatures(jit: SimpleNamespace) -> dict[str, tuple]:
    """Each kernel's argument types as the triangulation functions pass them, read off the JIT kernels after
    they ran on a tiny trial with every method."""
    import numpy as np

    from anatomocap.core.triangulation import strategic, temporal

    rng = np.random.default_rng(0)
    n_frames = 40
    centers = np.array([[4.0, 0, 1.5], [0, 4, 1.5], [-4, 0, 1.5], [0, -4, 1.5]])
    truth = np.array([0.0, 0, 1]) + np.cumsum(rng.normal(0, 0.005, (n_frames, 2, 3)), axis=0)
    directions = truth[None] - centers[:, None, None] + rng.normal(0, 0.002, (4, n_frames, 2, 3))
    weights = rng.uniform(0.5, 1, (4, n_frames, 2))
    loaded = strategic._kernels
    strategic._kernels = jit
    try:
        strategic.triangulate_strategic(centers, directions, weights)
        strategic.triangulate_all_cameras(centers, directions, weights)
        temporal.triangulate_temporal(centers, directions, weights, frame_rate=50.0)
    finally:
        strategic._kernels = loaded
    signatures = {}
    for kernel in vars(jit):
        (signatures[kernel],) = getattr(jit, kernel).signatures
    return signatures


def _return_type(dispatcher, arguments):
    """The signature ``return(arguments)`` of a JIT kernel, from its compiled overload."""
    return dispatcher.overloads[arguments].signature.return_type(*arguments)


def _wrapper(dispatcher):
    """A function of the kernel's parameters that calls it, for the build to export: the kernel itself is
    then compiled with its own options (``error_model="numpy"``: a singular system divides by zero into
    inf/NaN, which the kernels test for), where pycc would compile an exported function with its defaults.
    pycc needs the exported function's arity, hence the generated ``def``."""
    parameters = ", ".join(inspect.signature(dispatcher.py_func).parameters)
    namespace = {"kernel": dispatcher}
    exec(f"def call({parameters}):\n    return kernel({parameters})\n", namespace)  # noqa: S102 (our own names)
    return namespace["call"]


def build(output_dir: Path = _HERE) -> Path:
    """Compile the kernels into ``output_dir`` under the current key (older builds there are removed).

    Returns:
        The extension's path.

    Raises:
        RuntimeError: the compile failed (the message names the cause, e.g. no C compiler).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending deprecation
        from numba.pycc import CC
        from numba.pycc import compiler as pycc_compiler

    class GilFreeFlags(pycc_compiler.Flags):
        """numba's compile flags with ``release_gil``: the exported wrappers run without the GIL."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.release_gil = True

    jit = jit_kernels()
    signatures = _signatures(jit)
    name = f"{PREFIX}{build_key()}"
    compiler = CC(name)
    compiler.target_cpu = "host"
    compiler.verbose = False
    for kernel, arguments in signatures.items():
        compiler.export(kernel, _return_type(getattr(jit, kernel), arguments))(_wrapper(getattr(jit, kernel)))

    with tempfile.TemporaryDirectory(prefix="anatomocap-aot-") as scratch:
        compiler.output_dir = scratch
        original_flags = pycc_compiler.Flags
        pycc_compiler.Flags = GilFreeFlags  # pycc makes its own Flags() for the exports: for this compile, these
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                compiler.compile()
        except Exception as error:  # distutils' CompileError, LinkError, …: all end the build alike
            raise RuntimeError(f"the kernels could not be compiled ahead of time: {error}") from error
        finally:
            pycc_compiler.Flags = original_flags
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
