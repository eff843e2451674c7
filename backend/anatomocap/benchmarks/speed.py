"""Benchmark of strategic triangulation: compiled kernel vs the literal reference, on one CPU core.

Builds a SIMULATED, seeded trial with the project's simulator (``core.synthetic``: the procedural walker,
a fitted 8-camera ring at 1.7 m, 1920×1200 px, f = 1500 px, and the one documented detector-error model),
then times, on the same data in the same run:

- ``triangulate_strategic`` on the whole trial (default 10 minutes at 50 fps = 30,000 frames); numba's
  compile time is measured separately (fresh cache directory) and excluded from the throughput;
- ``triangulate_strategic_reference`` on the first ``--reference-frames`` frames, extrapolated to frames/s,
  and the agreement of both on those frames;
- ``triangulate_all_cameras`` (the "weighted" method) on the whole trial;
- ``triangulate_strategic`` on the whole trial again with a thread per core the process was given, where it
  was given more than one (every other figure is of one core);
- the peak resident memory while triangulating the whole trial;
- the whole process as a user runs it: ``anatomocap --help``, and ``anatomocap triangulate`` of a written
  trial of ``--process-frames`` frames (calibration TOML + detections .npz → TRC and quality report), start-up,
  reading, pixel → ray, the kernel and writing included, in a child process (the kernels' ahead-of-time build
  where it is current, else numba's cache warm, as on every run after the first); wall and CPU time and the
  child's peak resident memory.
Times are the best of ``--repeats`` runs (the machine may be shared; the load average is recorded).

Writes its section of docs/benchmarks.md (other sections are kept). Runs in a process of its own, because
the thread and cache settings must precede numba's import:

    anatomocap bench speed [--record]          (or: python -m anatomocap.benchmarks.speed [--minutes 10]
                                                 [--reference-frames 20] [--repeats 3] [--process-frames 12000]
                                                 [--no-write])
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

# One thread everywhere, and a fresh numba cache (removed at exit) so that the compile time is a real one.
for _name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"
os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="anatomocap-bench-numba-")
atexit.register(shutil.rmtree, os.environ["NUMBA_CACHE_DIR"], ignore_errors=True)

import argparse  # noqa: E402
import datetime  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

from anatomocap.benchmarks.record import BENCHMARKS_MD, machine_description, record_section  # noqa: E402
from anatomocap.core.detections import Detections  # noqa: E402
from anatomocap.core.markerset import RRIS40_LABELS  # noqa: E402
from anatomocap.core.synthetic.corruption import CorruptionModel  # noqa: E402
from anatomocap.core.synthetic.procedural import procedural_walk  # noqa: E402
from anatomocap.core.synthetic.scene import simulate_scene  # noqa: E402
from anatomocap.core.triangulation import (  # noqa: E402
    StrategicConfig,
    aot,
    triangulate_all_cameras,
    triangulate_strategic,
)
from anatomocap.core.triangulation.reference import triangulate_strategic_reference  # noqa: E402
from anatomocap.io.calibration_toml import write_calibration_toml  # noqa: E402
from anatomocap.io.detections_npz import write_detections  # noqa: E402

# --- scene ------------------------------------------------------------------------------------------------

#: Length of the simulated walk that is tiled to the trial's length (a longer straight walk would need a
#: larger ring and make the subject small in the images).
SCENE_SECONDS = 6.0


def _scene(frame_rate: float, seed: int):
    walk = procedural_walk(int(SCENE_SECONDS * 200) + 1, 200.0, rng=seed)
    return simulate_scene(walk, None, CorruptionModel.default(), np.random.default_rng(seed), frame_rate=frame_rate)


def write_trial_files(folder: Path, n_frames: int, frame_rate: float, seed: int) -> tuple[Path, Path]:
    """The trial of ``make_trial`` as the command reads it: ``calibration.toml`` and ``detections.npz``."""
    scene = _scene(frame_rate, seed)
    detections = scene.detections
    repeats = -(-n_frames // detections.n_frames)
    keypoints = np.tile(detections.keypoints, (1, repeats, 1, 1))[:, :n_frames]
    calibration, detections_path = folder / "calibration.toml", folder / "detections.npz"
    write_calibration_toml(scene.rig, calibration, metadata={"simulated": True})
    write_detections(Detections(keypoints, detections.camera_names, detections.keypoint_names,
                                detections.frame_rate, dict(detections.metadata)), detections_path)
    return calibration, detections_path


def make_trial(n_frames: int, frame_rate: float, seed: int):
    """A trial of ``n_frames`` from the project's simulator (``core.synthetic``): the procedural walker seen by
    a fitted 8-camera ring (1920×1200 px, f = 1500 px, 1.7 m high) through the default detector model, its
    ``SCENE_SECONDS`` tiled end to end.

    Returns:
        rig, truth (F, K, 3), directions (C, F, K, 3), weights (C, F, K), seconds spent on pixel → ray.
    """
    scene = _scene(frame_rate, seed)
    repeats = -(-n_frames // scene.detections.n_frames)
    keypoints = np.tile(scene.detections.keypoints, (1, repeats, 1, 1))[:, :n_frames]
    truth = np.tile(scene.ground_truth.points, (repeats, 1, 1))[:n_frames]
    start = time.perf_counter()
    directions = scene.rig.rays(keypoints[..., :2])
    rays_s = time.perf_counter() - start
    weights = np.where(np.isfinite(keypoints[..., 0]), keypoints[..., 2], 0.0).astype(np.float64)
    return scene.rig, truth, directions, weights, rays_s


# --- measurement ------------------------------------------------------------------------------------------

def _status_kib(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"{field} not in /proc/self/status")


def _reset_peak_rss() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def _errors_mm(points: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    error = np.linalg.norm(points - truth, axis=-1) * 1000
    return float(np.nanmean(error)), float(np.isfinite(error).mean())


def _best_of(repeats: int, call):
    """(shortest wall time in seconds, last result) of ``repeats`` calls: the least disturbed run."""
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = call()
        best = min(best, time.perf_counter() - start)
    return best, result


#: Runs a command from a small interpreter and prints its wall and CPU time and peak memory: Linux counts a
#: forked child's memory before its exec in its peak, so the command must not be forked from this big process.
_LAUNCHER = """
import json, os, subprocess, sys, time
with open(sys.argv[1], "wb") as out:
    start = time.perf_counter()
    process = subprocess.Popen(sys.argv[2:], stdout=out, stderr=subprocess.STDOUT)
    _, status, usage = os.wait4(process.pid, 0)
    wall_s = time.perf_counter() - start
print(json.dumps({"exit": os.waitstatus_to_exitcode(status), "wall_s": wall_s,
                  "cpu_s": usage.ru_utime + usage.ru_stime, "rss_mib": usage.ru_maxrss / 1024}))
"""


def _child(command: list[str], log: Path) -> tuple[float, float, float]:
    """(wall s, CPU s (user + system), peak resident MiB) of a command run to its end, output to ``log``."""
    done = subprocess.run([sys.executable, "-c", _LAUNCHER, str(log), *command], capture_output=True,
                          text=True, check=True)
    run = json.loads(done.stdout)
    if run["exit"] != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({run['exit']}): {log.read_text()[-2000:]}")
    return run["wall_s"], run["cpu_s"], run["rss_mib"]


def _best_child(repeats: int, command: list[str], log: Path) -> tuple[float, float, float]:
    """The run with the shortest wall time of ``repeats`` runs, and the largest peak memory of them."""
    runs = [_child(command, log) for _ in range(repeats)]
    wall_s, cpu_s, _ = min(runs)
    return wall_s, cpu_s, max(r[2] for r in runs)


def whole_process(n_frames: int, frame_rate: float, repeats: int, seed: int) -> dict:
    """``anatomocap --help`` and ``anatomocap triangulate`` of a written trial, as child processes (they
    inherit this process's core, thread settings and numba cache directory)."""
    command = [sys.executable, "-m", "anatomocap.cli"]
    with tempfile.TemporaryDirectory(prefix="anatomocap-bench-process-") as scratch:
        folder = Path(scratch)
        calibration, detections = write_trial_files(folder, n_frames, frame_rate, seed)
        triangulate = [*command, "triangulate", str(calibration), str(detections), "-o",
                       str(folder / "markers.trc"), "--report", str(folder / "quality.json")]
        _child(triangulate, folder / "log.txt")  # fills numba's cache for the child processes, if needed
        help_s = _best_child(repeats, [*command, "--help"], folder / "log.txt")[0]
        wall_s, cpu_s, rss_mib = _best_child(repeats, triangulate, folder / "log.txt")
    return {"process_frames": n_frames, "help_s": help_s, "process_s": wall_s, "process_cpu_s": cpu_s,
            "process_rss_mib": rss_mib, "process_fps": n_frames / wall_s}


def pin_to_one_core() -> None:
    """Run this process on one core (the first it may use), where the platform allows it."""
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass


def run(minutes: float, frame_rate: float, reference_frames: int, repeats: int, seed: int) -> dict:
    try:
        cores = os.sched_getaffinity(0)
    except (AttributeError, OSError):
        cores = {0}
    pin_to_one_core()
    cv2.setNumThreads(1)
    config = StrategicConfig()
    figures: dict = {"frames": int(round(minutes * 60 * frame_rate)), "frame_rate": frame_rate,
                     "minutes": minutes, "reference_frames": reference_frames, "markers": len(RRIS40_LABELS),
                     "config": config.to_dict(), "repeats": repeats,
                     "load_average": Path("/proc/loadavg").read_text().split()[:3]}

    # compile (fresh numba cache directory): first calls on a tiny trial
    rig, _, small_dirs, small_weights, _ = make_trial(8, frame_rate, seed + 1)
    start = time.perf_counter()
    triangulate_strategic(rig.centers_world, small_dirs, small_weights, config)
    triangulate_all_cameras(rig.centers_world, small_dirs, small_weights, config)
    figures["compile_s"] = time.perf_counter() - start
    figures["kernels"] = ("the ahead-of-time build (`core/triangulation/aot.py`)" if aot.is_built()
                          else "numba's JIT (no current ahead-of-time build)")

    rig, truth, directions, weights, rays_s = make_trial(figures["frames"], frame_rate, seed)
    figures["cameras"] = len(rig)
    figures["rays_s"] = rays_s
    seen = np.isfinite(directions[..., 0]) & (weights > 0)
    figures["rays_seen_share"] = float(seen.mean())
    figures["input_mib"] = (directions.nbytes + weights.nbytes) / 2**20
    del seen
    gc.collect()

    # the whole trial, strategic: peak memory of the first run, then the best time
    rss_before_kib = _status_kib("VmRSS")
    figures["peak_rss_reset"] = _reset_peak_rss()
    triangulate_strategic(rig.centers_world, directions, weights, config)
    figures["peak_rss_mib"] = _status_kib("VmHWM") / 1024
    figures["rss_before_mib"] = rss_before_kib / 1024
    figures["strategic_s"], strategic = _best_of(
        repeats, lambda: triangulate_strategic(rig.centers_world, directions, weights, config))
    figures["weighted_s"], weighted = _best_of(
        repeats, lambda: triangulate_all_cameras(rig.centers_world, directions, weights, config))

    # the same, a thread per core of those this process was given (markers in blocks side by side)
    figures["cores"] = len(cores)
    if len(cores) > 1:
        os.sched_setaffinity(0, cores)
        figures["threaded_s"], threaded = _best_of(repeats, lambda: triangulate_strategic(
            rig.centers_world, directions, weights, config, threads=len(cores)))
        pin_to_one_core()
        figures["threaded_same_bits"] = all(
            np.array_equal(getattr(threaded, name), getattr(strategic, name), equal_nan=True)
            for name in ("points_world", "camera_mask", "ray_count", "max_ray_distance_m"))
        del threaded

    # reference and fast on the same first frames
    d_sub, w_sub = directions[:, :reference_frames], weights[:, :reference_frames]
    figures["reference_s"], reference = _best_of(
        repeats, lambda: triangulate_strategic_reference(rig.centers_world, d_sub, w_sub, config))
    fast_sub = triangulate_strategic(rig.centers_world, d_sub, w_sub, config)
    both = np.isfinite(reference.points_world[..., 0]) & np.isfinite(fast_sub.points_world[..., 0])
    figures["agreement_same_cameras"] = float(np.mean(reference.camera_mask == fast_sub.camera_mask))
    figures["agreement_max_diff_m"] = float(np.max(np.abs(reference.points_world[both]
                                                          - fast_sub.points_world[both]), initial=0.0))

    n = figures["frames"]
    figures["strategic_fps"] = n / figures["strategic_s"]
    figures["weighted_fps"] = n / figures["weighted_s"]
    if "threaded_s" in figures:
        figures["threaded_fps"] = n / figures["threaded_s"]
    figures["reference_fps"] = reference_frames / figures["reference_s"]
    figures["speedup"] = figures["strategic_fps"] / figures["reference_fps"]
    figures["strategic_error_mm"], figures["strategic_coverage"] = _errors_mm(strategic.points_world, truth)
    figures["weighted_error_mm"], figures["weighted_coverage"] = _errors_mm(weighted.points_world, truth)
    figures["mean_rays_strategic"] = float(strategic.ray_count[strategic.ray_count > 0].mean())
    return figures


def kernel_at(n_frames: int, frame_rate: float, repeats: int, seed: int) -> float:
    """Frames/s of ``triangulate_strategic`` alone on the first ``n_frames`` frames of the trial."""
    rig, _, directions, weights, _ = make_trial(n_frames, frame_rate, seed)
    seconds, _ = _best_of(repeats, lambda: triangulate_strategic(rig.centers_world, directions, weights))
    return n_frames / seconds


def section(figures: dict) -> str:
    f = figures
    rate = f["frame_rate"]
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    if f["peak_rss_reset"]:
        memory = (f"peak resident memory of the whole process while triangulating: **{f['peak_rss_mib']:.0f} "
                  f"MiB**, of which {f['rss_before_mib']:.0f} MiB were resident before (interpreter, numba, "
                  f"OpenCV, and the input rays: {f['input_mib']:.0f} MiB of float64 directions (C, F, K, 3) "
                  f"and weights (C, F, K)); the peak exceeds that by "
                  f"{f['peak_rss_mib'] - f['rss_before_mib']:.0f} MiB")
    else:
        memory = (f"peak resident memory of the whole process: {f['peak_rss_mib']:.0f} MiB (the peak could "
                  f"not be reset before triangulating, so it includes building the scene)")
    n = f["process_frames"]
    rows = [
        (f"`anatomocap triangulate`, whole process ({n:,} frames → TRC + report)", f"{f['process_fps']:,.0f}",
         f"{f['process_fps'] / rate:,.1f}", f"{f['process_s']:.2f} s wall ({f['process_cpu_s']:.2f} s CPU), start-up "
         f"included; the kernel alone on the same {n:,} frames: {f['kernel_process_frames_fps']:,.0f} frames/s"),
        ("strategic, compiled (`triangulate_strategic`)", f"{f['strategic_fps']:,.0f}",
         f"{f['strategic_fps'] / rate:,.1f}", f"whole trial, {f['strategic_s']:.2f} s"),
    ]
    if "threaded_fps" in f:
        rows.append((f"strategic, compiled, {f['cores']} threads on {f['cores']} cores (`threads={f['cores']}`)",
                     f"{f['threaded_fps']:,.0f}", f"{f['threaded_fps'] / rate:,.1f}",
                     f"whole trial, {f['threaded_s']:.2f} s: ×{f['threaded_fps'] / f['strategic_fps']:.2f} of one "
                     f"core; {'the same bits' if f['threaded_same_bits'] else '**results differ**'}"))
    rows += [
        ("strategic, reference (`triangulate_strategic_reference`)", f"{f['reference_fps']:,.2f}",
         f"{f['reference_fps'] / rate:,.3f}",
         f"**extrapolated** from the first {f['reference_frames']} frames ({f['reference_s']:.1f} s)"),
        ("weighted, all cameras (`triangulate_all_cameras`)", f"{f['weighted_fps']:,.0f}",
         f"{f['weighted_fps'] / rate:,.1f}", f"whole trial, {f['weighted_s']:.2f} s"),
    ]
    table = "\n".join("| " + " | ".join(row) + " |" for row in rows)
    return f"""## Strategic triangulation speed

Produced by `anatomocap bench speed --record` on {date}.
Machine: {machine_description()}, load average {' '.join(f['load_average'])}
at the start (the machine is shared: times are the best of {f['repeats']} runs); pinned to one core, one
thread (NUMBA/OMP/OPENBLAS threads = 1); Python {platform.python_version()}, numpy {np.__version__},
numba {numba.__version__}, OpenCV {cv2.__version__}. On a busy machine the figures are low: the lead may
re-record them on a quiet one.

Scene (SIMULATED, seeded): the procedural walker with the 40 RRIS40 markers seen by a fitted ring of
{f['cameras']} cameras (1920×1200 px, f = 1500 px, 1.7 m high) through the project's default detector model
(`anatomocap.core.synthetic.corruption`), {SCENE_SECONDS:g} s tiled to the trial's length; rays present for
{100 * f['rays_seen_share']:.0f} % of camera × marker × frame.
Trial: {f['minutes']:g} min at {rate:g} fps = {f['frames']:,} frames.
Config: `paper` preset `{f['config']}`.

| path | frames/s | × real time at {rate:g} fps | note |
|---|---|---|---|
{table}

- Start-up: `anatomocap --help` takes **{f['help_s']:.2f} s** (a fresh interpreter; the commands import the
  web stack, the database, torch and matplotlib only where they need them).
- Whole process, {n:,} frames: peak resident memory {f['process_rss_mib']:.0f} MiB.
- Speed-up of the compiled strategic path over the reference: **×{f['speedup']:,.0f}**.
- Kernels: {f['kernels']}; loading them, or compiling them with a fresh
  numba cache (both kernels; excluded above): {f['compile_s']:.1f} s.
- Memory, {f['minutes']:g}-minute trial: {memory}.
- Pixel → ray (OpenCV iterative undistortion, all cameras; not in the figures above): {f['rays_s']:.1f} s.
- Agreement on the reference frames: same cameras chosen in {100 * f['agreement_same_cameras']:.2f} % of
  marker-frames; largest coordinate difference {f['agreement_max_diff_m']:.1e} m.
- Accuracy on this scene (not a paper figure): strategic {f['strategic_error_mm']:.1f} mm mean error,
  {100 * f['strategic_coverage']:.1f} % coverage, {f['mean_rays_strategic']:.2f} rays per estimate;
  weighted {f['weighted_error_mm']:.1f} mm, {100 * f['weighted_coverage']:.1f} % coverage.
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="trial length (default 10)")
    parser.add_argument("--frame-rate", type=float, default=50.0)
    parser.add_argument("--reference-frames", type=int, default=20, help="frames timed with the reference")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each path; the best counts")
    parser.add_argument("--process-frames", type=int, default=12_000,
                        help="frames of the whole-process run of `anatomocap triangulate` (default 12,000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-write", action="store_true", help="print only; leave docs/benchmarks.md alone")
    args = parser.parse_args()
    figures = run(args.minutes, args.frame_rate, args.reference_frames, args.repeats, args.seed)
    figures["kernel_process_frames_fps"] = kernel_at(args.process_frames, args.frame_rate, args.repeats, args.seed)
    figures.update(whole_process(args.process_frames, args.frame_rate, args.repeats, args.seed))
    text = section(figures)
    print(text)
    if not args.no_write:
        record_section("speed", text)
        print(f"wrote the section to {BENCHMARKS_MD}")


if __name__ == "__main__":
    main()
