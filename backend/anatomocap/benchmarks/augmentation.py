"""Augmentation benchmark: OpenCap's LSTM augmenter v0.3 on real motion and on the real demo video.

``python -m anatomocap.benchmarks.augmentation [--record] [--skip-video]``

1. Accuracy on real motion (the marker-based recordings in ``shared/data/mocap``): the wild keypoints a video
   detector would give are synthesised (``core/synthetic/wild_keypoints.py``: joint centres by our formulas,
   heel and toe tips from the foot markers), seen by a fitted 8-camera ring at 60 fps through the documented
   detector corruption (``CorruptionModel.default()``, MediaPipe's keypoint set: no small toes, so they are
   derived), triangulated (strategic, paper preset) and augmented; the augmented markers are compared with the
   real ones at the same video times. Beside them: the direct path on the same scene (the 40 RRIS40 markers
   detected with the same corruption and rig, triangulated) and the augmenter fed the exact keypoints (its own
   error floor). Published anchors: 13.2 mm for directly detected RRIS40 markers (Jatesiktat et al.), 33.2 mm
   for OpenCap on the RRIS40 test set.
2. How much the rate matters: a 50 fps scene augmented after resampling to the trained 60 Hz and at 50 Hz as is.
3. Speed: augmentation time per 1,000 frames at 60 Hz (one CPU thread), and at 200 Hz (resampling included).
4. The pose2sim demo video end to end (MediaPipe → strategic triangulation → augment → joint centres):
   coverage, segment-length steadiness, left/right symmetry, our Bell & Brand hips against the augmenter's,
   and the whole trial's wall time with the new stage.

Subject measurements: the recordings carry no height or mass; the height is estimated from the markers
(median temple height above the median heel-marker height + 0.15 m: temple to vertex ≈ 12 cm, heel marker
≈ 3 cm above the floor), the mass taken as 70 kg. The demo subject: 1.72 m and 70 kg, the values of Pose2Sim's
demo configuration (its ``participant_mass`` and its example height), not measured.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.augmentation.names import APPROXIMATE_RRIS40
from anatomocap.core.detection.mediapipe_pose import MEDIAPIPE_KEYPOINTS
from anatomocap.core.evaluation.errors import evaluate
from anatomocap.core.markerset import RRIS40_LABELS
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.synthetic.corruption import CorruptionModel
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.rig import fit_ring_rig
from anatomocap.core.synthetic.scene import simulate_scene
from anatomocap.core.synthetic.wild_keypoints import simulate_wild_scene, wild_keypoints
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.triangulation import PRESETS
from anatomocap.core.vertical import to_z_up
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.io.ground_truth import read_ground_truth

RECORDINGS = ("rris-walking.tsv", "rris-static.tsv", "biobuddy-right-hip.c3d", "biobuddy-static.c3d")
MASS_KG = 70.0
DEMO_HEIGHT_M, DEMO_MASS_KG = 1.72, 70.0
SEED = 12


def estimated_height_m(markers: Trajectories) -> float:
    """Standing height from a Z-up recording (module docstring)."""
    temple = np.nanmedian(0.5 * (markers.marker("RTEMP")[:, 2] + markers.marker("LTEMP")[:, 2]))
    heel = np.nanmedian(np.fmin(markers.marker("RFCC")[:, 2], markers.marker("LFCC")[:, 2]))
    return float(temple - heel + 0.15)


def _stats(estimate: Trajectories, truth: Trajectories, names: list[str]) -> dict[str, tuple[float, float, float]]:
    """{marker: (mean, median, p95) mm} and ``"all"`` pooled."""
    report = evaluate(estimate, truth, names=names)
    out = {name: (s.mean_m * 1e3, s.median_m * 1e3, s.p95_m * 1e3) for name, s in report.per_marker.items()}
    overall = report.overall
    out["all"] = (overall.mean_m * 1e3, overall.median_m * 1e3, overall.p95_m * 1e3)
    return out


def accuracy(recording: str, augmenter) -> dict:
    """Augmented, direct and exact-keypoint errors on one recording (module docstring, 1)."""
    truth_mocap, _ = to_z_up(read_ground_truth(shared_data_dir() / "mocap" / recording))
    height = estimated_height_m(truth_mocap)
    rig = fit_ring_rig(truth_mocap.points)
    wild = simulate_wild_scene(truth_mocap, rig, CorruptionModel.default(), SEED, frame_rate=60.0,
                               keypoints=MEDIAPIPE_KEYPOINTS)
    keypoints = reconstruct(rig, wild.scene.detections, "strategic", PRESETS["paper"]).markers
    augmented = augmenter.augment(keypoints, height, MASS_KG).markers
    names = [n for n in RRIS40_LABELS if n in augmented.names and n in wild.anatomical.names]
    exact = augmenter.augment(wild.scene.ground_truth.select(wild.keypoints), height, MASS_KG).markers
    direct_scene = simulate_scene(truth_mocap, rig, CorruptionModel.default(), SEED, frame_rate=60.0)
    direct = reconstruct(rig, direct_scene.detections, "strategic", PRESETS["paper"]).markers
    return {"recording": recording, "frames": augmented.n_frames, "height_m": height, "names": names,
            "augmented": _stats(augmented, wild.anatomical, names),
            "exact": _stats(exact, wild.anatomical, names),
            "direct": _stats(direct, direct_scene.ground_truth, names)}


def rate_effect(augmenter_60, augmenter_native) -> dict[str, float]:
    """Mean error (mm) of a 50 fps scene augmented at the trained 60 Hz and at its own 50 Hz."""
    truth, _ = to_z_up(read_ground_truth(shared_data_dir() / "mocap" / "rris-walking.tsv"))
    wild = simulate_wild_scene(truth, None, CorruptionModel.clean(), SEED, frame_rate=50.0)
    keypoints = wild.scene.ground_truth.select(wild.keypoints)
    height = estimated_height_m(truth)
    out = {}
    for label, augmenter in (("resampled to 60 Hz", augmenter_60), ("fed at 50 Hz", augmenter_native)):
        markers = augmenter.augment(keypoints, height, MASS_KG).markers
        names = [n for n in RRIS40_LABELS if n in markers.names and n in wild.anatomical.names]
        out[label] = _stats(markers, wild.anatomical, names)["all"][0]
    return out


def speed_ms_per_1000(augmenter, frame_rate: float, repeats: int = 5) -> float:
    """Median wall time (ms) of augmenting 1,000 frames at ``frame_rate``."""
    keypoints = wild_keypoints(procedural_walk(1000, frame_rate, rng=0))
    augmenter.augment(keypoints, 1.7, 70.0)
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        augmenter.augment(keypoints, 1.7, 70.0)
        times.append(time.perf_counter() - started)
    return float(np.median(times) * 1e3)


def demo_trial() -> dict:
    """The pose2sim demo end to end (module docstring, 4)."""
    from anatomocap.pipeline.augment import augment_files
    from anatomocap.pipeline.detect import DetectorSpec, detect_files
    from anatomocap.pipeline.triangulate import triangulate_files

    demo = shared_data_dir() / "video" / "pose2sim-demo"
    videos = sorted((demo / "videos").glob("cam0*.mp4"))
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        started = time.perf_counter()
        detect_files(calibration, videos, DetectorSpec("mediapipe"), out / "d.npz", workers=2)
        detected = time.perf_counter()
        triangulate_files(calibration, out / "d.npz", out / "m.trc", method="strategic")
        triangulated = time.perf_counter()
        result = augment_files(out / "m.trc", out / "a.trc", height_m=DEMO_HEIGHT_M, mass_kg=DEMO_MASS_KG,
                               joint_centres_path=out / "jc.trc")
        finished = time.perf_counter()
    augmented = result.augmented
    block = augmented.markers.select(augmented.augmented_names).points
    markers, centres = augmented.markers, result.joint_centres

    def length(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.norm(a - b, axis=1)

    segments = {"pelvis width (RASIS-LASIS)": {"": length(markers.marker("RASIS"), markers.marker("LASIS"))}}
    pairs = {"thigh (HJC-KJC)": ("HJC", "KJC", centres), "shank (KJC-AJC)": ("KJC", "AJC", centres),
             "foot (FCC-FMT1)": ("FCC", "FMT1", markers), "knee width (FLE-FME)": ("FLE", "FME", markers),
             "upper arm (ACR-HLE)": ("ACR", "HLE", markers)}
    for title, (a, b, source) in pairs.items():
        segments[title] = {s: length(source.marker(s + a), source.marker(s + b)) for s in "RL"}
    return {"frames": markers.n_frames, "coverage": float(np.isfinite(block).all(axis=(1, 2)).mean()),
            "segments": {title: {side: (float(np.nanmean(v)), float(np.nanstd(v) / np.nanmean(v)))
                                 for side, v in sides.items()} for title, sides in segments.items()},
            "hips": result.hip_comparison,
            "times_s": {"detect": detected - started, "triangulate": triangulated - detected,
                        "augment + joint centres": finished - triangulated, "whole": finished - started}}


def _accuracy_table(results: list[dict]) -> list[str]:
    lines = ["| marker | " + " | ".join(r["recording"] for r in results) + " |",
             "|---|" + "---|" * len(results)]
    names = [n for n in RRIS40_LABELS if any(n in r["names"] for r in results)] + ["all"]

    def cell(result: dict, name: str) -> str:
        if name not in result["augmented"]:
            return "—"
        a, e, d = result["augmented"][name], result["exact"][name], result["direct"][name]
        return f"{a[0]:.0f} / {a[1]:.0f} / {a[2]:.0f} (exact {e[0]:.0f}; direct {d[0]:.0f})"

    for name in names:
        label = f"{name} ≈" if name in APPROXIMATE_RRIS40 else name
        lines.append(f"| {label} | " + " | ".join(cell(r, name) for r in results) + " |")
    return lines


def run(record: bool, skip_video: bool) -> str:
    augmenter = load_opencap_lstm()
    results = [accuracy(recording, augmenter) for recording in RECORDINGS]
    rates = rate_effect(augmenter, load_opencap_lstm(trained_rate_hz=None))
    speed = {rate: speed_ms_per_1000(augmenter, rate) for rate in (60.0, 200.0)}
    demo = None if skip_video else demo_trial()
    load = os.getloadavg()[0]
    lines = [
        "## Augmentation (OpenCap LSTM v0.3: wild keypoints → anatomical markers)",
        "",
        f"`python -m anatomocap.benchmarks.augmentation --record` on {machine_description()}, {today()}; "
        f"onnxruntime on one CPU thread; load average {load:.1f} at the end (other work shares these cores).",
        "",
        "### Accuracy on real motion (SIMULATED video of real marker-based recordings)",
        "",
        "Wild keypoints synthesised from each recording (joint centres by our formulas, heel/toe tips from the foot "
        "markers; `core/synthetic/wild_keypoints.py`), MediaPipe's keypoint set (small toes derived), a fitted "
        "8-camera ring at 60 fps, the default detector corruption (seed "
        f"{SEED}), strategic triangulation, augmentation; errors against the real markers at the same times. "
        "Cells: augmented mean / median / p95 mm (exact: the augmenter fed the exact keypoints, mean; direct: the "
        "RRIS40 markers themselves detected with the same corruption and rig and triangulated, mean). ≈: the "
        "OpenCap marker is only approximately that landmark. Height estimated from the markers "
        "(" + ", ".join(f"{r['recording']} {r['height_m']:.2f} m" for r in results) + f"), mass {MASS_KG:g} kg.",
        "",
        *_accuracy_table(results),
        "",
        "Published anchors: directly detected RRIS40 markers 13.2 mm (Jatesiktat et al.); OpenCap's augmenter on "
        "the RRIS40 test set 33.2 mm. Pooled augmented means here: "
        + ", ".join(f"{r['recording']} {r['augmented']['all'][0]:.1f} mm (direct path "
                    f"{r['direct']['all'][0]:.1f} mm)" for r in results) + ". The augmented error is the "
        "augmenter's own (the exact-keypoint floor is within about 1 mm of it): the detector and triangulation add "
        "little. The simulated direct path is far below the paper's 13.2 mm because the default corruption on a "
        "fitted ring is kinder than a real detector; the comparison of the two paths on the same scene holds.",
        "",
        "### The trained rate",
        "",
        "RRIS walking seen at 50 fps, exact keypoints: pooled mean error "
        + ", ".join(f"{label} {value:.1f} mm" for label, value in rates.items()) + ".",
        "",
        "### Speed",
        "",
        f"Augmentation (both networks, gap policy, joint inputs) per 1,000 frames: {speed[60.0]:.0f} ms at 60 Hz; "
        f"{speed[200.0]:.0f} ms for 1,000 frames at 200 Hz (resampled to 60 Hz and back).",
    ]
    if demo is not None:
        segment_rows = []
        for title, sides in demo["segments"].items():
            values = ", ".join(f"{side} {m * 1000:.0f} mm (CV {cv:.1%})".strip() for side, (m, cv) in sides.items())
            symmetry = ""
            if set(sides) == {"R", "L"}:
                r, lft = sides["R"][0], sides["L"][0]
                symmetry = f"{abs(r - lft) / (0.5 * (r + lft)):.1%}"
            segment_rows.append(f"| {title} | {values} | {symmetry} |")
        times = demo["times_s"]
        lines += [
            "",
            "### The pose2sim demo video end to end (real video, 4 cameras × 100 frames, 60 fps)",
            "",
            f"MediaPipe → strategic triangulation → augment (height {DEMO_HEIGHT_M} m, mass {DEMO_MASS_KG:g} kg: "
            "Pose2Sim's demo values, not measured) → joint centres. All augmented markers present in "
            f"{demo['coverage']:.0%} of the {demo['frames']} frames (goal ≥ 95 %).",
            "",
            "| segment from the markers | mean length (coefficient of variation over the trial) | left/right "
            "difference |",
            "|---|---|---|",
            *segment_rows,
            "",
            "Our Bell & Brand hip centres (from the augmented ASIS/PSIS) against the augmenter's own "
            "(`RHJC_study`/`LHJC_study`): "
            + ", ".join(f"{name} mean {f['mean_mm']:.0f} mm, p95 {f['p95_mm']:.0f} mm"
                        for name, f in demo["hips"].items())
            + ".",
            "",
            "Wall time: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
            + f" (the new stage is {times['augment + joint centres'] / times['whole']:.1%} of the trial).",
        ]
    text = "\n".join(lines)
    print(text)
    if record:
        record_section("augmentation", text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    parser.add_argument("--skip-video", action="store_true", help="leave out the demo video (no MediaPipe run)")
    args = parser.parse_args()
    run(args.record, args.skip_video)


if __name__ == "__main__":
    main()
