"""The lab's own placement (a residual on top of OpenCap's augmenter) against OpenCap's alone, on real
marker-based recordings held out by recording, and across labs (issues 19 and 29).

Per lab with two recordings in ``shared/data/mocap`` (RRIS: walking + static; biobuddy: right-hip movements
+ static), in both directions: learn the lab's correction from one recording (``core.augmenter_training``,
the ``default`` preset) and test on the lab's other recording (another motion, never seen in training) and
on the other lab's two recordings. Both augmenters get the same input keypoints, synthesised from the
ground-truth markers (``core.synthetic.wild_keypoints``) and reduced to what MediaPipe gives
(``data.INPUT_KEYPOINTS``: OpenCap derives the small toes): ``perfect`` (exactly the synthesis) and ``noisy``
(``--draws`` fixed draws of the training's keypoint errors, errors pooled over them, each then through the
temporal model's output smoother, as the service's default triangulation hands keypoints to the augmenter:
``augmentations.corrupt_keypoints``). Errors are per RRIS40
marker the lab model corrects, both models' markers against the recording's own in every frame where all
exist. Each lab model is trained twice in the same run: ``before``, the ``default`` preset (no gate), and
``gated``, the same with the per-marker gate (``train``; ``--gate-blocks``, ``--gate-margin-mm``): both
columns and both counts of markers worse than OpenCap are reported. Also: training time, inference time per
1,000 frames. On the same-lab scenes, the gated model's error per marker split in the segment's frame
(``_decomposition``) into its constant part (the length of the mean error vector: what a placement correction
could still fix) and its varying part (the mean distance left once that mean is removed: what no fixed
correction can fix, the floor of this model on that scene). A same-lab pair whose pelvis widths
(``core.static_posture.pelvis_widths_mm``) differ by more than the kinematics' ``static_pelvis_mismatch_m`` had its
markers placed apart: there is no placement to carry over, and its goal reads so. ``bmc-walk1.trc`` (lower
body only: no shoulders for OpenCap's inputs) and
``pig-stairs-movement.c3d`` (no medial knee or ankle markers for the keypoints' joint centres) cannot be scenes.

``--bounds`` repeats the held-out scenes (perfect keypoints) for other values of ``bound_mm`` (the default
was chosen on them: ``config.AugmenterTrainingConfig``).

    python -m anatomocap.benchmarks.lab_augmenter [--record] [--iterations N] [--bounds 15,20,30,40]
        [--gate-blocks 4] [--gate-margin-mm 0.5] [--draws 8]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.augmenter_training.augmentations import corrupt_keypoints
from anatomocap.core.augmenter_training.config import PRESETS
from anatomocap.core.augmenter_training.data import INPUT_KEYPOINTS
from anatomocap.core.augmenter_training.residual import ResidualAugmenter, marker_rotations
from anatomocap.core.augmenter_training.train import train_residual
from anatomocap.core.kinematics import KinematicsConfig, pelvis_mismatches
from anatomocap.core.static_posture import RRIS40_POSTURE, pelvis_widths_mm
from anatomocap.core.synthetic.wild_keypoints import wild_keypoints
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.pipeline.augmenter_training import prepare, read_recordings

#: lab → its two recordings.
LABS = {"RRIS": ("rris-walking.tsv", "rris-static.tsv"),
        "biobuddy": ("biobuddy-right-hip.c3d", "biobuddy-static.c3d")}
CONDITIONS = ("perfect", "noisy")
#: The goal on a held-out recording of the lab the model learnt from (issue 29).
GOAL_MM = 25.0


def _inputs(recording, condition: str, draws: int = 1) -> list[Trajectories]:
    """The scene's inputs: the synthesised keypoints MediaPipe gives, ``perfect`` (one) or ``noisy`` (``draws``
    fixed draws of errors, seeds 7, 8, …: one draw's left/right swaps and slow offsets move a scene's mean by
    several mm)."""
    wild = wild_keypoints(recording.markers).select(INPUT_KEYPOINTS)
    if condition != "noisy":
        return [wild]
    return [wild.with_points(corrupt_keypoints(wild.points, wild.names, PRESETS["default"].augmentation,
                                               recording.markers.frame_rate, np.random.default_rng(7 + draw)))
            for draw in range(draws)]


def _errors_mm(augmenter, recording, inputs: list[Trajectories], names) -> dict[str, np.ndarray]:
    """Per marker of ``names`` the error samples (mm) against the recording, pooled over ``inputs``, frames
    where every one exists."""
    rows = []
    for keypoints in inputs:
        markers = augmenter.augment(keypoints, recording.height_m, recording.mass_kg).markers
        rows.append(1000 * np.stack([np.linalg.norm(markers.marker(n) - recording.markers.marker(n), axis=1)
                                     for n in names], axis=1))
    distance = np.concatenate(rows)
    distance = distance[np.isfinite(distance).all(axis=1)]
    return {name: distance[:, k] for k, name in enumerate(names)}


def _decomposition(augmenter, recording, inputs: list[Trajectories], names) -> dict[str, float]:
    """The error split in each marker's segment frame, mean over ``names`` (mm): ``constant``, the length of
    the mean error vector (what a fixed correction could still remove); ``varying``, the mean distance to
    that mean (what it cannot: this model's floor on the scene). Pooled over ``inputs``, frames where every
    marker and frame exist."""
    parts = []
    for keypoints in inputs:
        markers = augmenter.augment(keypoints, recording.height_m, recording.mass_kg).markers
        error = np.stack([recording.markers.marker(n) - markers.marker(n) for n in names], axis=1)
        rotations = marker_rotations(keypoints.points, keypoints.names, names, augmenter.correction.frames)
        parts.append(1000 * np.einsum("fmji,fmj->fmi", rotations, error))
    local = np.concatenate(parts)
    local = local[np.isfinite(local).all(axis=(1, 2))]
    mean = local.mean(axis=0)
    return {"constant": float(np.linalg.norm(mean, axis=1).mean()),
            "varying": float(np.linalg.norm(local - mean, axis=2).mean(axis=1).mean())}


def _placed_apart(a, b) -> dict | None:
    """Both recordings' pelvis widths {ASIS, PSIS: (a mm, b mm)} where the kinematics would warn that their
    markers were placed apart (``core.kinematics.pelvis_mismatches``, ``static-markers-differ``), else None."""
    widths = [pelvis_widths_mm(r.markers, RRIS40_POSTURE) for r in (a, b)]
    if not pelvis_mismatches({"static": widths[0], "trial": widths[1]}, KinematicsConfig().static_pelvis_mismatch_m):
        return None
    return {name: (widths[0][name], widths[1][name]) for name in widths[0]
            if widths[0][name] is not None and widths[1][name] is not None}


def _mean(errors: dict[str, np.ndarray]) -> float:
    return float(np.mean(np.concatenate(list(errors.values()))))


def _bound_sweep(recordings: dict, lab_of: dict, opencap, config, bounds) -> list[dict]:
    """Pooled held-out errors (perfect keypoints) for each bound: lab model, OpenCap, markers worse."""
    rows = []
    for bound in bounds:
        for train_file, recording in recordings.items():
            train_set, lab_markers = prepare([recording])
            trained = train_residual(train_set, INPUT_KEYPOINTS, lab_markers, opencap, replace(config, bound_mm=bound))
            ours = ResidualAugmenter(opencap, trained.correction, "sweep", "bench")
            names = trained.correction.marker_names
            for test_file, test in recordings.items():
                if test_file != train_file:
                    keypoints = _inputs(test, "perfect")
                    mine = _errors_mm(ours, test, keypoints, names)
                    theirs = _errors_mm(opencap, test, keypoints, names)
                    rows.append({"bound_mm": bound, "model": train_file, "scene": test_file,
                                 "same_lab": lab_of[test_file] == lab_of[train_file], "lab_mm": _mean(mine),
                                 "opencap_mm": _mean(theirs),
                                 "worse": sum(np.mean(mine[n]) > np.mean(theirs[n]) for n in names)})
                    print(rows[-1], flush=True)
    return rows


def run(data: Path, *, iterations: int | None = None, record: bool = False, bounds=(), gate_blocks: int = 4,
        gate_margin_mm: float = 0.5, draws: int = 8) -> dict:
    started = time.perf_counter()
    mocap = data / "mocap"
    opencap = load_opencap_lstm()
    config = PRESETS["default"] if iterations is None else replace(PRESETS["default"], max_iterations=iterations)
    recordings = {file: read_recordings([mocap / file])[0] for files in LABS.values() for file in files}
    lab_of = {file: lab for lab, files in LABS.items() for file in files}
    before_config, gated_config = config, replace(config, gate_blocks=gate_blocks, gate_margin_mm=gate_margin_mm)
    trained_rows, scenes, per_marker = [], [], {}
    for train_file, recording in recordings.items():
        train_set, lab_markers = prepare([recording])
        before = train_residual(train_set, INPUT_KEYPOINTS, lab_markers, opencap, before_config)
        trained = train_residual(train_set, INPUT_KEYPOINTS, lab_markers, opencap, gated_config)
        models = {"before": ResidualAugmenter(opencap, before.correction, "before", "bench"),
                  "lab": ResidualAugmenter(opencap, trained.correction, f"{lab_of[train_file]} residual", "bench")}
        names = trained.correction.marker_names
        offsets_mm = 1000 * np.linalg.norm(trained.correction.offsets_m, axis=1)
        gate = trained.training["gate"]
        trained_rows.append({"model": train_file, "lab": lab_of[train_file], "markers": len(names),
                             "seconds_of_data": trained.training["seconds"], "frames": trained.training["frames"],
                             "elapsed_s": trained.training["elapsed_s"],
                             "before_elapsed_s": before.training["elapsed_s"], "train_mm": trained.train_error_mm,
                             "before_train_mm": before.train_error_mm,
                             "opencap_train_mm": trained.base_train_error_mm,
                             "zeroed": gate["zeroed"] if gate else [],
                             "offset_median_mm": float(np.median(offsets_mm)),
                             "offset_max_mm": float(offsets_mm.max())})
        print(trained_rows[-1], flush=True)
        for test_file, test in recordings.items():
            if test_file == train_file:
                continue
            for condition in CONDITIONS:
                keypoints = _inputs(test, condition, draws)
                theirs = _errors_mm(opencap, test, keypoints, names)
                errors = {label: _errors_mm(model, test, keypoints, names) for label, model in models.items()}
                worse = {label: [n for n in names if np.mean(mine[n]) > np.mean(theirs[n])]
                         for label, mine in errors.items()}
                same_lab = lab_of[test_file] == lab_of[train_file]
                row = {"model": train_file, "scene": test_file, "same_lab": same_lab,
                       "placed_apart": _placed_apart(recording, test) if same_lab else None,
                       "decomposition": (_decomposition(models["lab"], test, keypoints, names) if same_lab else None),
                       "condition": condition, "lab_mm": _mean(errors["lab"]), "before_mm": _mean(errors["before"]),
                       "opencap_mm": _mean(theirs), "markers": len(names), "worse": worse["lab"],
                       "before_worse": worse["before"], "frames": len(next(iter(theirs.values())))}
                scenes.append(row)
                print({k: v for k, v in row.items() if "worse" not in k}, len(worse["before"]), "→",
                      len(worse["lab"]), "markers worse", flush=True)
                if condition == "perfect":
                    per_marker[(train_file, test_file)] = tuple({n: float(np.mean(e[n])) for n in names} for e in (
                        errors["lab"], errors["before"], theirs))
    speed = _inference_speed(models["lab"], opencap, recordings[LABS["RRIS"][0]])
    sweep = _bound_sweep(recordings, lab_of, opencap, config, bounds)
    result = {"trained": trained_rows, "scenes": scenes, "per_marker": per_marker, "speed": speed, "sweep": sweep,
              "elapsed_s": time.perf_counter() - started, "load": os.getloadavg(), "config": gated_config,
              "draws": draws}
    print(speed)
    if record:
        record_section("lab-augmenter", _markdown(result))
    return result


def _inference_speed(augmenter, opencap, recording) -> dict:
    """Seconds per 1,000 frames of 200 Hz keypoints (the RRIS walk tiled to 2,000 frames), each model."""
    wild = wild_keypoints(recording.markers).select(INPUT_KEYPOINTS)
    frames = 2000
    keypoints = Trajectories(np.resize(wild.points, (frames,) + wild.points.shape[1:]), wild.names, wild.frame_rate)
    out = {}
    for label, model in (("lab", augmenter), ("opencap", opencap)):
        model.augment(keypoints, recording.height_m, recording.mass_kg)
        start = time.perf_counter()
        model.augment(keypoints, recording.height_m, recording.mass_kg)
        out[label] = (time.perf_counter() - start) / frames * 1000
    return out


def _markdown(result: dict) -> str:
    config = result["config"]
    load = result["load"]
    swept = list(dict.fromkeys(r["bound_mm"] for r in result["sweep"]))
    bounds = f" --bounds {','.join(f'{b:g}' for b in swept)}" if swept else ""
    lines = ["## Lab augmenter: the lab's placement on top of OpenCap's, against OpenCap's alone (real mocap, "
             "held out by recording)", "",
             f"`python -m anatomocap.benchmarks.lab_augmenter --record{bounds}` on {today()}, {machine_description()}, "
             f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (machine shared with other work); "
             f"{result['elapsed_s']:.0f} s in all.", "",
             "The lab model is OpenCap's LSTM v0.3 followed by one correction per marker, a fixed vector in the "
             "frame of its segment (`core/augmenter_training/residual.py`; the arm frames "
             f"`{config.segment_frames}`, `segment_frames.py`), learnt from ONE recording of the lab "
             f"(the `default` preset: the clean keypoints and {config.noisy_draws} noisy copies, corrections "
             f"bounded at {config.bound_mm:g} mm, pulled toward zero with a prior of {config.prior_s:g} s, "
             f"{config.max_iterations} Adam steps): `before`, the default, as on main. `gated`: the same training "
             "with the per-marker gate, an option (`core/augmenter_training/train.py`, `gate_blocks`, "
             f"`gate_margin_mm`): the recording is cut into {config.gate_blocks} blocks of time, the correction "
             "learnt on all but one and measured on that one, in turn, and a marker keeps its correction only "
             f"where it lowers that marker's error on every block by more than {config.gate_margin_mm:g} mm, else "
             "it stays at OpenCap's place. Both are trained in the same run. Inputs: keypoints synthesised from "
             "each recording's markers, MediaPipe's set (OpenCap derives the small toes), `perfect` or `noisy` "
             f"({result['draws']} fixed draws of the training's keypoint errors, errors pooled over them, each "
             "then through the temporal model's output smoother, as "
             "the service's default triangulation hands them to the augmenter; the noisy training copies "
             "alike); heights estimated from the markers, mass 70 kg. Errors: mean distance to the recording's own "
             "markers over the 29 RRIS40 markers both give, every frame. The lab's other markers (head, sternum, "
             "xiphoid, T10) have no OpenCap counterpart and are not given. Goal (issue 29): ≤ 25 mm on the lab's "
             "held-out recording, never worse than OpenCap elsewhere, marker by marker.", "",
             "Training (one torch thread):", "",
             "| learnt from | lab | seconds of data | frames | time: gated / before | training error: gated / before "
             "/ OpenCap | correction length (gated): median / max | zeroed by the gate |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["trained"]:
        zeroed = f"{len(r['zeroed'])}: {', '.join(r['zeroed'])}" if r["zeroed"] else "none"
        lines.append(f"| {r['model']} | {r['lab']} | {r['seconds_of_data']:.1f} s | {r['frames']} | "
                     f"{r['elapsed_s']:.0f} / {r['before_elapsed_s']:.0f} s | {r['train_mm']:.1f} / "
                     f"{r['before_train_mm']:.1f} / {r['opencap_train_mm']:.1f} mm | "
                     f"{r['offset_median_mm']:.0f} / {r['offset_max_mm']:.0f} mm | {zeroed} |")
    lines += ["", "Held-out scenes (never trained on, never looked at by the gate), mean mm over the 29 markers; "
              "`worse` = markers whose mean error is above OpenCap's on that scene:", "",
              "| learnt from | scene | scene is | keypoints | lab model: gated (before) | OpenCap | gated − OpenCap "
              "| goal (gated) | markers worse: before → gated | worse, gated |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["scenes"]:
        kind = "same lab, other motion" if r["same_lab"] else "other lab"
        goal = ((f"≤ {GOAL_MM:g}: {'yes' if r['lab_mm'] <= GOAL_MM else 'NO'}") if r["same_lab"] else
                f"≤ OpenCap: {'yes' if r['lab_mm'] <= r['opencap_mm'] else 'NO'}")
        if r["placed_apart"]:
            kind = "same lab, markers placed apart (pelvis widths " + ", ".join(
                f"{name} {x:.0f} / {y:.0f} mm" for name, (x, y) in r["placed_apart"].items()) + ")"
            goal = f"≤ {GOAL_MM:g}: n/a, no placement to carry over ({r['lab_mm']:.1f} mm)"
        worse = ", ".join(r["worse"]) if r["worse"] else "none"
        lines.append(f"| {r['model']} | {r['scene']} | {kind} | {r['condition']} | {r['lab_mm']:.1f} "
                     f"({r['before_mm']:.1f}) | {r['opencap_mm']:.1f} | {r['lab_mm'] - r['opencap_mm']:+.1f} | "
                     f"{goal} | {len(r['before_worse'])} → {len(r['worse'])} | {worse} |")
    lines += ["", "Same-lab scenes, the gated model's error split in each marker's segment frame (mean over the "
              "markers, mm): `constant`, the length of the mean error vector, what a fixed placement correction "
              "could still remove; `varying`, the mean distance to that mean, what no fixed correction can (the "
              "floor of this model on the scene, reached only by a correction learnt on the scene itself):", "",
              "| learnt from | scene | keypoints | lab model (gated) | constant left | varying (floor) |",
              "|---|---|---|---|---|---|"]
    for r in result["scenes"]:
        if r["decomposition"]:
            d = r["decomposition"]
            lines.append(f"| {r['model']} | {r['scene']} | {r['condition']} | {r['lab_mm']:.1f} | "
                         f"{d['constant']:.1f} | {d['varying']:.1f} |")
    zeroed = {r["model"]: set(r["zeroed"]) for r in result["trained"]}
    for model in dict.fromkeys(m for m, _ in result["per_marker"]):
        tests = [t for m, t in result["per_marker"] if m == model]
        lines += ["", f"Per marker, learnt from `{model}`, perfect keypoints, mean mm, lab model gated (before) / "
                  "OpenCap:", "", "| marker | " + " | ".join(f"`{t}`" for t in tests) + " |",
                  "|---|" + "---|" * len(tests)]
        for name in result["per_marker"][(model, tests[0])][0]:
            cells = []
            for t in tests:
                mine, before, theirs = result["per_marker"][(model, t)]
                mark = " ▲" if mine[name] > theirs[name] else ""
                cells.append(f"{mine[name]:.1f} ({before[name]:.1f}) / {theirs[name]:.1f}{mark}")
            lines.append(f"| {name}{' ○' if name in zeroed[model] else ''} | " + " | ".join(cells) + " |")
    if result["sweep"]:
        pairs = list(dict.fromkeys((r["model"], r["scene"]) for r in result["sweep"]))
        lines += ["", "The bound `bound_mm` (the default was chosen on this table, so the figures above are not an "
                  "independent test of it): pooled mean mm, lab model without the gate (the default) / OpenCap "
                  "(markers worse), perfect keypoints:",
                  "", "| learnt from → scene | " + " | ".join(f"{b:g} mm" for b in swept) + " |",
                  "|---|" + "---|" * len(swept)]
        for model, scene in pairs:
            cells = [f"{r['lab_mm']:.1f} / {r['opencap_mm']:.1f} ({r['worse']})" for r in result["sweep"]
                     if (r["model"], r["scene"]) == (model, scene)]
            lines.append(f"| {model} → {scene} | " + " | ".join(cells) + " |")
    speed = result["speed"]
    lines += ["", "▲: the gated lab model is worse than OpenCap on that marker; ○: the gate zeroed the marker's "
              "correction (OpenCap's place).", "",
              f"Inference, 2,000 frames of 200 Hz keypoints: lab model {speed['lab']:.3f} s per 1,000 frames, "
              f"OpenCap alone {speed['opencap']:.3f} s per 1,000 frames (the CPU, one thread; shared machine)."]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    parser.add_argument("--data", type=Path, default=None, help="the shared data folder")
    parser.add_argument("--iterations", type=int, default=None, help="cap the training steps")
    parser.add_argument("--bounds", default="", help="other bound_mm values to compare, e.g. 15,20,30,40")
    parser.add_argument("--gate-blocks", type=int, default=4, help="the gated model's blocks of time")
    parser.add_argument("--gate-margin-mm", type=float, default=0.5, help="the gated model's margin")
    parser.add_argument("--draws", type=int, default=8, help="draws of keypoint errors per noisy scene")
    args = parser.parse_args()
    bounds = [float(b) for b in args.bounds.split(",") if b.strip()]
    run(args.data or shared_data_dir(), iterations=args.iterations, record=args.record, bounds=bounds,
        gate_blocks=args.gate_blocks, gate_margin_mm=args.gate_margin_mm, draws=args.draws)


if __name__ == "__main__":
    main()
