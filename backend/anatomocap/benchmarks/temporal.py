"""The temporal model against paper-strategic and weighted triangulation (issue 18; docs/temporal-model.md).

Scenes: every marker-based recording of ``shared/data/mocap`` (and the procedural subject) projected into a
fitted 8-camera ring at 50 fps and corrupted by the ``default`` and ``harsh`` detector models
(``core.synthetic.corruption``), seeds 0…N−1. The temporal model's parameters were chosen on
``rris-walking.tsv`` with the default corruption, seeds 0 and 1 (``TUNED_ON``); every other scene is held out.

Per source, corruption and method, pooled over markers, frames and seeds: mean, p95, AUC to 100 mm, coverage
of the marker errors; what smoothing does to motion: RMS error of the speed and of the acceleration (central
differences of the positions, both sides alike), and per marker the error of its peak speed (the trial's
largest speed) and the shift of that peak's time. Cost: the temporal stage's time per frame beyond strategic
triangulation on a long trial. Everything here is SIMULATED data.

    anatomocap bench temporal [--seeds 3] [--record]     (or: python -m anatomocap.benchmarks.temporal)
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.cores import usable_cores
from anatomocap.core.evaluation import error_stats
from anatomocap.core.triangulation import (
    TemporalConfig,
    apply_temporal_model,
    detection_rays,
    triangulate_all_cameras,
    triangulate_strategic,
    triangulate_temporal,
)
from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from

METHODS = ("strategic", "temporal", "weighted")
RECORDINGS = ("rris-walking.tsv", "biobuddy-right-hip.c3d", "pig-stairs-movement.c3d", "bmc-walk1.trc")
#: (recording, corruption, seeds) the temporal model's parameters were chosen on.
TUNED_ON = ("rris-walking.tsv", "default", (0, 1))
#: Half-width of the window around the true peak in which the estimate's peak is looked for, frames.
PEAK_WINDOW_FRAMES = 10
#: A marker's peak counts for the time shift only when its true peak speed is this many times its median
#: speed (a marked event such as a foot's swing; a flat speed profile has no well-defined peak time).
PEAK_PROMINENCE = 2.0


def _peak_time(speed: np.ndarray, index: int) -> float:
    """Sub-frame time (in frames) of the maximum at ``index``: the vertex of the parabola through it and its
    two neighbours (the index itself at the ends or next to a missing value)."""
    if 0 < index < speed.size - 1 and np.isfinite(speed[index - 1: index + 2]).all():
        left, middle, right = speed[index - 1: index + 2]
        curvature = left - 2 * middle + right
        if curvature < 0:
            return index + 0.5 * (left - right) / curvature
    return float(index)


def default_sources() -> list[str]:
    """The recordings that are here, and the procedural subject."""
    folder = shared_data_dir() / "mocap"
    return [str(folder / name) for name in RECORDINGS if (folder / name).is_file()] + [PROCEDURAL]


def _label(source: str) -> str:
    return Path(source).name if source != PROCEDURAL else "procedural (built-in)"


def _speed(points: np.ndarray, rate: float) -> np.ndarray:
    """(F, K) speed by central differences, m/s; NaN at the ends and next to a missing sample."""
    speed = np.full(points.shape[:2], np.nan)
    speed[1:-1] = np.linalg.norm(points[2:] - points[:-2], axis=-1) * rate / 2
    return speed


def _velocity_acceleration(points: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, K, 3) velocity (m/s) and acceleration (m/s²) by central differences; NaN at the ends."""
    velocity = np.full_like(points, np.nan)
    acceleration = np.full_like(points, np.nan)
    velocity[1:-1] = (points[2:] - points[:-2]) * rate / 2
    acceleration[1:-1] = (points[2:] - 2 * points[1:-1] + points[:-2]) * rate ** 2
    return velocity, acceleration


@dataclass
class _Pool:
    """Samples of one method over the scenes of one source and corruption."""

    errors: list
    truth: list
    velocity: list
    acceleration: list
    peak_speed: dict
    peak_shift: dict

    @classmethod
    def new(cls) -> _Pool:
        return cls([], [], [], [], {}, {})

    def add(self, names: Sequence[str], estimate: np.ndarray, truth: np.ndarray, rate: float) -> None:
        has_truth = np.isfinite(truth).all(axis=-1)
        errors = np.linalg.norm(estimate - truth, axis=-1)
        errors[~has_truth] = np.nan
        self.errors.append(errors.ravel())
        self.truth.append(has_truth.ravel())
        v_est, a_est = _velocity_acceleration(estimate, rate)
        v_true, a_true = _velocity_acceleration(truth, rate)
        self.velocity.append(np.linalg.norm(v_est - v_true, axis=-1).ravel())
        self.acceleration.append(np.linalg.norm(a_est - a_true, axis=-1).ravel())
        s_est, s_true = _speed(estimate, rate), _speed(truth, rate)
        for k, name in enumerate(names):
            if not np.isfinite(s_true[:, k]).any():
                continue
            peak = int(np.nanargmax(s_true[:, k]))
            window = s_est[max(0, peak - PEAK_WINDOW_FRAMES): peak + PEAK_WINDOW_FRAMES + 1, k]
            if not np.isfinite(window).any():
                continue
            self.peak_speed.setdefault(name, []).append(float(np.nanmax(window) - s_true[peak, k]))
            if s_true[peak, k] >= PEAK_PROMINENCE * np.nanmedian(s_true[:, k]):
                first = max(0, peak - PEAK_WINDOW_FRAMES)
                found = first + int(np.nanargmax(window))
                shift = _peak_time(s_est[:, k], found) - _peak_time(s_true[:, k], peak)
                self.peak_shift.setdefault(name, []).append(abs(shift) / rate)

    def summary(self) -> dict:
        stats = error_stats(np.concatenate(self.errors), np.concatenate(self.truth)).to_dict()
        peak = np.concatenate([v for v in self.peak_speed.values()])
        shift = np.concatenate([v for v in self.peak_shift.values()] or [[np.nan]])
        rms = lambda values: float(np.sqrt(np.nanmean(np.concatenate(values) ** 2)))  # noqa: E731
        return {**stats, "velocity_rms_m_s": rms(self.velocity), "acceleration_rms_m_s2": rms(self.acceleration),
                "peak_speed_error_mean_abs_m_s": float(np.mean(np.abs(peak))),
                "peak_speed_error_mean_m_s": float(np.mean(peak)),
                "peak_speed_error_worst_m_s": float(peak[np.argmax(np.abs(peak))]),
                "peak_time_shift_mean_ms": float(np.mean(shift) * 1e3),
                "peak_time_shift_max_ms": float(np.max(shift) * 1e3)}


def evaluate_source(source: str, corruption: str, seeds: Sequence[int],
                    temporal: TemporalConfig) -> tuple[dict[str, _Pool], int]:
    """All three methods on one scene per seed. Returns ({method: pool}, total frames)."""
    pools = {m: _Pool.new() for m in METHODS}
    frames = 0
    for seed in seeds:
        scene = simulate_scene_from(source, seed=seed, corruption=corruption)
        rate = scene.detections.frame_rate
        names = scene.detections.keypoint_names
        truth = scene.ground_truth.select(names).points
        rays = detection_rays(scene.rig, scene.detections)
        frames += scene.detections.n_frames
        results = {"strategic": triangulate_strategic(*rays),
                   "temporal": triangulate_temporal(*rays, frame_rate=rate, temporal=temporal),
                   "weighted": triangulate_all_cameras(*rays)}
        for method, result in results.items():
            pools[method].add(names, result.points_world, truth, rate)
    return pools, frames


def temporal_cost(n_frames: int = 12_000, repeats: int = 3) -> dict:
    """Best-of seconds of strategic triangulation and of the temporal model applied to its result, on one
    long simulated trial (8 cameras × 40 markers)."""
    from anatomocap.benchmarks.speed import make_trial

    rig, _, directions, weights, _ = make_trial(n_frames, 50.0, seed=0)
    centers = rig.centers_world
    warm = triangulate_strategic(centers, directions[:, :50], weights[:, :50])
    apply_temporal_model(centers, directions[:, :50], weights[:, :50], warm, frame_rate=50.0)
    best = {"strategic": np.inf, "temporal_model": np.inf}
    for _ in range(repeats):
        start = time.perf_counter()
        strategic = triangulate_strategic(centers, directions, weights)
        best["strategic"] = min(best["strategic"], time.perf_counter() - start)
        start = time.perf_counter()
        apply_temporal_model(centers, directions, weights, strategic, frame_rate=50.0)
        best["temporal_model"] = min(best["temporal_model"], time.perf_counter() - start)
    return {"frames": n_frames, "cores": usable_cores(), **{f"{m}_s": s for m, s in best.items()}}


def run(sources: Sequence[str], *, seeds: int = 3, corruptions: Sequence[str] = ("default", "harsh"),
        record: bool = False, with_cost: bool = True, echo: Callable[[str], None] = print) -> dict:
    """Run the benchmark, print its tables and optionally record them in docs/benchmarks.md."""
    temporal = TemporalConfig()
    started = time.perf_counter()
    results: dict = {}
    per_marker: dict = {}
    lines = ["| source | tuned on? | corruption | frames | method | mean mm | p95 mm | AUC | coverage | "
             "speed RMS m/s | accel. RMS m/s² | peak speed error m/s (mean abs / mean / worst) | "
             "peak time shift ms (mean / max) |", "|---" * 13 + "|"]
    for corruption in corruptions:
        for source in sources:
            pools, frames = evaluate_source(source, corruption, range(seeds), temporal)
            tuned = (_label(source) == TUNED_ON[0] and corruption == TUNED_ON[1])
            tuned_text = f"yes (seeds {', '.join(map(str, TUNED_ON[2]))})" if tuned else "no"
            for method, pool in pools.items():
                row = pool.summary()
                results[(_label(source), corruption, method)] = row
                if corruption == "default" and not tuned:
                    for name, values in pool.peak_speed.items():
                        cell = per_marker.setdefault(name, {}).setdefault(method, ([], []))
                        cell[0].extend(values)
                        cell[1].extend(pool.peak_shift.get(name, []))
                text = (f"| {_label(source)} | {tuned_text} | {corruption} | {frames} | {method} | "
                        f"{row['mean_mm']:.2f} | {row['p95_mm']:.2f} | {row['auc']:.3f} | {row['coverage']:.2%} | "
                        f"{row['velocity_rms_m_s']:.3f} | {row['acceleration_rms_m_s2']:.1f} | "
                        f"{row['peak_speed_error_mean_abs_m_s']:.3f} / {row['peak_speed_error_mean_m_s']:+.3f} / "
                        f"{row['peak_speed_error_worst_m_s']:+.3f} | {row['peak_time_shift_mean_ms']:.1f} / "
                        f"{row['peak_time_shift_max_ms']:.1f} |")
                lines.append(text)
                echo(text)
    marker_lines = ["| marker | strategic | temporal | weighted |", "|---|---|---|---|"]
    for name, methods in per_marker.items():
        cells = []
        for method in METHODS:
            values, shifts = (np.array(v) for v in methods[method])
            shift = f"{np.mean(shifts) * 1e3:.1f} ms" if shifts.size else "–"
            cells.append(f"{np.mean(np.abs(values)):.3f} ({np.mean(values):+.3f}); {shift}")
        marker_lines.append(f"| {name} | " + " | ".join(cells) + " |")
    cost = temporal_cost() if with_cost else None
    if cost is not None:
        total = cost["strategic_s"] + cost["temporal_model_s"]
        cost_text = (f"Cost on one trial of {cost['frames']:,} frames × 40 markers × 8 cameras (the speed "
                     f"benchmark's tiled procedural walk, default corruption, {cost['cores']} core(s) allowed, "
                     f"best of 3, both in the same run): strategic triangulation {cost['strategic_s']:.2f} s "
                     f"({cost['frames'] / cost['strategic_s']:,.0f} frames/s); the temporal model on its result "
                     f"{cost['temporal_model_s']:.2f} s ({cost['temporal_model_s'] / cost['frames'] * 1e6:.0f} µs "
                     f"per frame, {cost['temporal_model_s'] / cost['strategic_s']:.0%} of strategic); "
                     f"method `temporal` in all {cost['frames'] / total:,.0f} frames/s.")
        echo(cost_text)
        results["cost"] = cost
    elapsed = time.perf_counter() - started
    if record:
        load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
        record_section("temporal", "\n".join([
            "## Temporal model vs paper-strategic vs weighted triangulation (SIMULATED scenes)",
            "",
            f"`anatomocap bench temporal --seeds {seeds} --record` on {today()}, {machine_description()}, load "
            f"average {load}; {elapsed:.0f} s. 8-camera ring fitted to each recording, 1920×1200, f = 1500 px, "
            f"50 fps, seeds 0…{seeds - 1}; the temporal model's `robust-smoother` preset "
            f"(`{temporal.to_dict()}`), chosen on {TUNED_ON[0]} with the {TUNED_ON[1]} corruption, seeds "
            f"{TUNED_ON[2][0]} and {TUNED_ON[2][1]}: every other row is a scene it was not tuned on. Errors "
            "pooled over markers, frames and seeds; speed and acceleration by central differences of the "
            "positions (the ground truth's alike); peak speed: each marker's largest speed in the trial, "
            f"the estimate's looked for within ±{PEAK_WINDOW_FRAMES} frames of the true peak; peak time "
            "shift: between the two peaks' sub-frame times (parabola through the peak and its neighbours), "
            f"for the markers whose true peak is at least {PEAK_PROMINENCE:g}× their median speed.",
            "",
            *lines,
            "",
            "Peak-speed error per marker, default corruption, pooled over the scenes not tuned on: mean "
            "absolute error (mean signed error) in m/s; mean shift of the peak's time in ms (one frame = 20 ms; "
            "– where the peak is not marked enough).",
            "",
            *marker_lines,
            "",
            *([cost_text] if cost is not None else []),
        ]))
    return results


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="*", help="recordings or 'procedural' (default: all)")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--record", action="store_true", help="write the tables into docs/benchmarks.md")
    parser.add_argument("--no-cost", action="store_true", help="skip the long-trial timing")
    args = parser.parse_args(argv)
    run(args.sources or default_sources(), seeds=args.seeds, record=args.record, with_cost=not args.no_cost)


if __name__ == "__main__":
    main()
