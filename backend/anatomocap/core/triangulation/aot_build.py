"""Building the triangulation kernels ahead of time (``numba.pycc``; see ``aot`` for why and how a build is
found and loaded): ``python -m anatomocap.core.triangulation.aot_build`` builds when the current build is
missing (scripts/_venv.sh runs it).

The kernels' argument types are read off numba's JIT kernels after the triangulation functions ran them on a
tiny trial (:func:`_signatures`), so this module imports ``strategic`` and ``temporal``; they import only
``aot``.
"""

from __future__ import annotations

import importlib
import inspect
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path
from types import SimpleNamespace

from anatomocap.core.triangulation.aot import PACKAGE_DIR, PREFIX, build_key, is_built, jit_kernels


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


def build(output_dir: Path = PACKAGE_DIR) -> Path:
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


if __name__ == "__main__":
    raise SystemExit(main())
