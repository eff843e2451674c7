"""Strategic triangulation of this checkout against another one's, interleaved in one process.

On a machine whose speed swings from minute to minute, timings taken minutes apart compare nothing; this
loads both versions' ``core/triangulation/strategic.py`` and ``_kernels.py`` side by side in one process
(the rest of the package is this checkout's) and times them alternately on the same rays: the SIMULATED,
seeded trial of ``benchmarks.speed`` (8 cameras × 40 markers), one pinned core, one thread, a fresh numba
cache (both as ``benchmarks.speed`` sets them). It prints both
versions' best and median frames/s, the ratio of the bests and the median of the paired ratios, and whether
both chose the same cameras.

    python -m anatomocap.benchmarks.speed_ab --baseline-source DIR [--frames 600] [--rounds 30]

``DIR`` is a checkout of anatomocap (e.g. ``git worktree add /tmp/base <commit>``) whose ``strategic.py`` has
the same ``triangulate_strategic(centers, directions, weights)`` call.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

# first: benchmarks.speed sets one thread and a fresh numba cache directory before numba is imported
from anatomocap.benchmarks.speed import make_trial, pin_to_one_core  # isort: skip
import anatomocap.core.triangulation as triangulation_package  # isort: skip

_HERE = Path(triangulation_package.__file__).parent


def load_version(folder: Path, tag: str):
    """``triangulate_strategic`` of the ``strategic.py`` and ``_kernels.py`` in ``folder``, as modules of their
    own (``tag`` keeps their names, and numba's cache entries, apart)."""
    kernels = _load(folder / "_kernels.py", f"anatomocap_ab_{tag}_kernels")
    strategic = _load(folder / "strategic.py", f"anatomocap_ab_{tag}_strategic")
    strategic._kernels = kernels  # the module global its triangulate_strategic calls
    return strategic.triangulate_strategic


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def run(baseline_source: Path, frames: int, rounds: int, seed: int = 0) -> dict:
    """Time baseline and current alternately (the order swapped every round); returns the figures."""
    folder = baseline_source / "backend" / "anatomocap" / "core" / "triangulation"
    if not (folder / "strategic.py").is_file():
        raise SystemExit(f"{baseline_source} is not a checkout of anatomocap (no {folder / 'strategic.py'})")
    pin_to_one_core()
    rig, _, directions, weights, _ = make_trial(frames, 50.0, seed)
    versions = [load_version(folder, "baseline"), load_version(_HERE, "current")]
    results = [version(rig.centers_world, directions, weights) for version in versions]  # compiles
    seconds: list[list[float]] = [[], []]
    for round_index in range(rounds):
        for index in (0, 1) if round_index % 2 == 0 else (1, 0):
            start = time.perf_counter()
            versions[index](rig.centers_world, directions, weights)
            seconds[index].append(time.perf_counter() - start)
    times = np.array(seconds)
    both = np.isfinite(results[0].points_world[..., 0]) & np.isfinite(results[1].points_world[..., 0])
    return {"frames": frames, "rounds": rounds,
            "baseline_best_fps": frames / times[0].min(), "baseline_median_fps": frames / np.median(times[0]),
            "current_best_fps": frames / times[1].min(), "current_median_fps": frames / np.median(times[1]),
            "speedup_best": times[0].min() / times[1].min(),
            "speedup_paired_median": float(np.median(times[0] / times[1])),
            "same_cameras": float(np.mean(results[0].camera_mask == results[1].camera_mask)),
            "max_difference_m": float(np.max(np.abs(results[0].points_world[both] - results[1].points_world[both]),
                                             initial=0.0))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-source", type=Path, required=True, help="a checkout of anatomocap")
    parser.add_argument("--frames", type=int, default=600, help="frames of the trial timed (default 600)")
    parser.add_argument("--rounds", type=int, default=30, help="timed runs of each version (default 30)")
    args = parser.parse_args()
    f = run(args.baseline_source, args.frames, args.rounds)
    print(f"{f['frames']} frames × {f['rounds']} rounds, alternating, one core")
    print(f"baseline ({args.baseline_source}): best {f['baseline_best_fps']:,.0f}, median "
          f"{f['baseline_median_fps']:,.0f} frames/s")
    print(f"current: best {f['current_best_fps']:,.0f}, median {f['current_median_fps']:,.0f} frames/s")
    print(f"speed-up: ×{f['speedup_best']:.3f} (bests), ×{f['speedup_paired_median']:.3f} (median of paired "
          f"ratios); same cameras in {100 * f['same_cameras']:.2f} % of marker-frames, largest coordinate "
          f"difference {f['max_difference_m']:.1e} m")


if __name__ == "__main__":
    main()
