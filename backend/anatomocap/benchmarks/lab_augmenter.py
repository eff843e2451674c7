"""The lab's own augmenter against OpenCap's on held-out marker-based recordings (issue 19).

Per lab with two or more usable recordings in ``shared/data/mocap`` (RRIS: walking + static; biobuddy:
right-hip movements + static): train on the dynamic recording (early stopping on its last quarter, a block of
time), test on the lab's other recording (never seen in training), and on the other lab's recordings. Both
augmenters get the same input keypoints, synthesised from the ground-truth markers
(``core.synthetic.wild_keypoints``): ``perfect`` (exactly the synthesis) and ``noisy`` (the training
augmentations' triangulation and detection errors without the dropouts — both models fill gaps alike — one
fixed draw: ``augmentations.corrupt_keypoints``).
Errors are per RRIS40 marker, both models' markers compared with the recording's own, in every frame where
both exist. Also: training time and peak memory on this machine, inference time per 1,000 frames.

    python -m anatomocap.benchmarks.lab_augmenter [--record] [--iterations N]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.augmenter_training.augmentations import corrupt_keypoints
from anatomocap.core.augmenter_training.config import PRESETS
from anatomocap.core.augmenter_training.data import INPUT_KEYPOINTS
from anatomocap.core.augmenter_training.train import train_augmenter
from anatomocap.core.synthetic.wild_keypoints import wild_keypoints
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.augmenter_checkpoint import load_lab_augmenter, save_augmenter
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.pipeline.augmenter_training import prepare, read_recordings

#: lab → (training recording, held-out test recording of the same lab).
LABS = {"RRIS": ("rris-walking.tsv", "rris-static.tsv"),
        "biobuddy": ("biobuddy-right-hip.c3d", "biobuddy-static.c3d")}
CONDITIONS = ("perfect", "noisy")


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _keypoints(recording, condition: str, rate_hz: float, seed: int) -> Trajectories:
    """The scene's input: the synthesised wild keypoints, perfect or with one fixed draw of errors."""
    wild = wild_keypoints(recording.markers)
    if condition == "noisy":
        config = replace(PRESETS["default"].augmentation, dropout_rate_hz=0.0)
        points = corrupt_keypoints(wild.points, wild.names, config, recording.markers.frame_rate,
                                   np.random.default_rng(seed))
        wild = wild.with_points(points)
    return wild


def _errors_mm(augmenter, recording, keypoints: Trajectories) -> dict[str, np.ndarray]:
    """Per RRIS40 marker the error samples (mm) of an augmenter's markers against the recording's."""
    result = augmenter.augment(keypoints, recording.height_m, recording.mass_kg)
    out = {}
    for name in result.augmented_names:
        if name in recording.markers.names:
            distance = 1000 * np.linalg.norm(result.markers.marker(name) - recording.markers.marker(name), axis=1)
            if np.isfinite(distance).any():
                out[name] = distance[np.isfinite(distance)]
    return out


def _summary(errors: dict[str, np.ndarray], names) -> float:
    values = [errors[n] for n in names if n in errors]
    return float(np.mean(np.concatenate(values))) if values else float("nan")


def run(data: Path, *, iterations: int | None = None, record: bool = False) -> dict:
    started = time.perf_counter()
    mocap = data / "mocap"
    opencap = load_opencap_lstm()
    trained_rows, scenes, per_marker, models = [], [], {}, {}
    folder = Path(tempfile.mkdtemp(prefix="lab-augmenter-bench-"))
    for lab, (train_file, _) in LABS.items():
        recording = read_recordings([mocap / train_file])[0]
        train_set, marker_names = prepare([recording])
        presets = ("default", "tcn") if lab == "RRIS" else ("tcn",)
        best = None
        for preset_name in presets:
            config = PRESETS[preset_name]
            if iterations is not None:
                config = replace(config, max_iterations=iterations)
            before = _peak_rss_mb()
            trained = train_augmenter(train_set, INPUT_KEYPOINTS, marker_names, config)
            path = folder / f"{lab}-{preset_name}.pt"
            save_augmenter(path, trained, name=f"{lab.lower()}-{preset_name}")
            weights = sum(p.numel() for p in trained.net.parameters())
            trained_rows.append({"lab": lab, "preset": preset_name, "architecture": config.network.architecture,
                                 "weights": weights, "frames": trained.training["frames"],
                                 "iterations": trained.log[-1]["iteration"], "best": trained.best_iteration,
                                 "stopped": trained.training["stopped"], "seconds": trained.training["seconds"],
                                 "holdout_mm": trained.holdout_error_mm, "rss_before_mb": before,
                                 "rss_after_mb": _peak_rss_mb()})
            print(trained_rows[-1], flush=True)
            if best is None or trained.holdout_error_mm < best[0]:
                best = (trained.holdout_error_mm, preset_name, path)
        models[lab] = (best[1], load_lab_augmenter(best[2]))
    for lab, (preset_name, augmenter) in models.items():
        for other_lab, (train_file, test_file) in LABS.items():
            scenes_of = ([(test_file, read_recordings([mocap / test_file])[0]),
                          (f"{train_file} last quarter*", _last_quarter(read_recordings([mocap / train_file])[0]))]
                         if other_lab == lab else
                         [(file, read_recordings([mocap / file])[0]) for file in (train_file, test_file)])
            for file, recording in scenes_of:
                for condition in CONDITIONS:
                    keypoints = _keypoints(recording, condition, augmenter.rate_hz, seed=7)
                    ours = _errors_mm(augmenter, recording, keypoints)
                    theirs = _errors_mm(opencap, recording, keypoints)
                    common = sorted(set(ours) & set(theirs))
                    row = {"model_lab": lab, "preset": preset_name, "scene": file, "same_lab": other_lab == lab,
                           "condition": condition, "ours_all_mm": _summary(ours, ours),
                           "ours_common_mm": _summary(ours, common), "opencap_common_mm": _summary(theirs, common),
                           "common": len(common), "ours_markers": len(ours)}
                    scenes.append(row)
                    print(row, flush=True)
                    if other_lab == lab and file == test_file:
                        per_marker[(lab, file, condition)] = (ours, theirs)
    speed = _inference_speed(models["RRIS"][1], opencap, mocap / LABS["RRIS"][0])
    elapsed = time.perf_counter() - started
    result = {"trained": trained_rows, "scenes": scenes, "speed": speed, "elapsed_s": elapsed}
    print(speed)
    if record:
        record_section("lab-augmenter", _markdown(result, per_marker))
    return result


def _last_quarter(recording):
    """The block of time the training held out for early stopping (``TrainingRecording.split``)."""
    cut = int(round(recording.markers.n_frames * (1 - PRESETS["default"].holdout_fraction)))
    markers = recording.markers
    block = Trajectories(markers.points[cut:], markers.names, markers.frame_rate, markers.time_s[cut:],
                         dict(markers.metadata))
    return replace(recording, markers=block)


def _inference_speed(augmenter, opencap, walking: Path) -> dict:
    """Seconds per 1,000 frames of 200 Hz keypoints (the RRIS walk tiled to 2,000 frames), each model."""
    recording = read_recordings([walking])[0]
    wild = wild_keypoints(recording.markers)
    frames = 2000
    points = np.resize(wild.points, (frames,) + wild.points.shape[1:]) if len(wild.points) < frames else \
        wild.points[:frames]
    keypoints = Trajectories(points, wild.names, wild.frame_rate)
    out = {}
    for label, model in (("lab", augmenter), ("opencap", opencap)):
        model.augment(keypoints, recording.height_m, recording.mass_kg)
        start = time.perf_counter()
        model.augment(keypoints, recording.height_m, recording.mass_kg)
        out[label] = (time.perf_counter() - start) / frames * 1000
    return out


def _markdown(result: dict, per_marker: dict) -> str:
    lines = ["## Lab augmenter: learnt from a lab's recordings, against OpenCap's (real mocap, held out by "
             "recording)", "",
             f"`python -m anatomocap.benchmarks.lab_augmenter --record` on {today()}, {machine_description()}, "
             f"load average {__import__('os').getloadavg()[0]:.1f} (machine shared); {result['elapsed_s']:.0f} s.",
             "", "Training (one recording per lab; early stopping on its last quarter, a block of time; one torch "
             "thread):", "",
             "| lab | preset | network | weights | frames (50 Hz) | iterations (best) | stopped | time | early-stop "
             "error | peak RSS |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["trained"]:
        lines.append(f"| {r['lab']} | {r['preset']} | {r['architecture']} | {r['weights']:,} | {r['frames']} | "
                     f"{r['iterations']} ({r['best']}) | {r['stopped']} | {r['seconds']:.0f} s | "
                     f"{r['holdout_mm']:.1f} mm | {r['rss_after_mb']:.0f} MB |")
    lines += ["", "Mean error (mm) on the scenes; `common` = the markers both models give (OpenCap has no head, "
              "sternum, xiphoid or T10 markers); `all` = every marker of the lab model. *The last quarter of the "
              "training recording was held out of training but chose the stopping point: same recording, same "
              "motion, not an independent test:", "",
              "| lab model | scene | same lab | keypoints | lab model, all | lab model, common | OpenCap, common "
              "| markers (common/all) |", "|---|---|---|---|---|---|---|---|"]
    for r in result["scenes"]:
        lines.append(f"| {r['model_lab']} ({r['preset']}) | {r['scene']} | {'yes' if r['same_lab'] else 'no'} | "
                     f"{r['condition']} | {r['ours_all_mm']:.1f} | {r['ours_common_mm']:.1f} | "
                     f"{r['opencap_common_mm']:.1f} | {r['common']}/{r['ours_markers']} |")
    for (lab, file, condition), (ours, theirs) in per_marker.items():
        if condition != "perfect":
            continue
        lines += ["", f"Per marker, {lab} model on `{file}` (held-out recording of its own lab), perfect "
                  "keypoints, mean mm:", "", "| marker | lab model | OpenCap |", "|---|---|---|"]
        for name in sorted(ours, key=lambda n: -float(np.mean(ours[n]))):
            theirs_mm = f"{np.mean(theirs[name]):.1f}" if name in theirs else "—"
            lines.append(f"| {name} | {np.mean(ours[name]):.1f} | {theirs_mm} |")
    speed = result["speed"]
    lines += ["", f"Inference, 2,000 frames of 200 Hz keypoints: lab model {speed['lab']:.2f} s per 1,000 frames, "
              f"OpenCap {speed['opencap']:.2f} s per 1,000 frames (both on the CPU, one thread)."]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    parser.add_argument("--data", type=Path, default=None, help="the shared data folder")
    parser.add_argument("--iterations", type=int, default=None, help="cap the training steps")
    args = parser.parse_args()
    run(args.data or shared_data_dir(), iterations=args.iterations, record=args.record)


if __name__ == "__main__":
    main()
