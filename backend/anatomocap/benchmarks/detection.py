"""Detection throughput on the real four-camera trial (pose2sim demo: 100 frames per camera at 60 fps,
1080/1088×1920, cam02 VP9, the others H.264).

Figures, each against a baseline measured in the same run:

- decoding alone (OpenCV/FFmpeg), frames per second per camera: the floor under every backend;
- MediaPipe Pose (full model) per camera, decoding included;
- the anatomical Keypoint R-CNN (67 keypoints) on the CPU per camera, decoding included. No trained
  weights are shipped, so the model has random weights; to cost what a trained model costs on a frame
  with one person, its keypoint head is limited to one box per frame (``detections_per_img = 1``);
- the whole trial (4 cameras → detections → strategic triangulation → joint centres) with one camera at a
  time, and with one camera per core: as before, in threads of one process (the same-run baseline), and now
  in a process each; and what it gives: joint centres against the peer's triangulation of another detector,
  bone-length steadiness.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import torch

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.detection.association import Candidates, associate_subject
from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn
from anatomocap.core.detection.mediapipe_pose import MEDIAPIPE_KEYPOINTS
from anatomocap.core.detection.rcnn_detector import KeypointRcnnDetector
from anatomocap.core.detections import Detections
from anatomocap.core.joint_centres import JOINT_CENTRE_NAMES
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.calibration import read_calibration
from anatomocap.io.detections_npz import write_detections
from anatomocap.io.trc import read_trc
from anatomocap.io.video import probe_video, read_frames
from anatomocap.pipeline.detect import (
    DetectorSpec,
    check_videos,
    default_workers,
    detect_camera,
    detect_files,
    match_videos,
    start_detection_server,
)
from anatomocap.pipeline.joint_centres import joint_centres_files
from anatomocap.pipeline.triangulate import triangulate_files


def _fps(frames: int, seconds: float) -> float:
    return frames / seconds if seconds > 0 else float("inf")


def decode_fps(video: Path) -> float:
    info = probe_video(video)
    started = time.perf_counter()
    frames = sum(len(batch) for _, batch in read_frames(info))
    return _fps(frames, time.perf_counter() - started)


def backend_fps(video: Path, make_detector: Callable[[], object], max_frames: int | None = None) -> float:
    info = probe_video(video)
    if max_frames is not None:
        info = type(info)(**{**info.__dict__, "frame_count": min(info.frame_count, max_frames)})
    detector = make_detector()
    started = time.perf_counter()
    detect_camera(video.stem, info, detector)
    seconds = time.perf_counter() - started
    detector.close()
    return _fps(info.frame_count, seconds)


def rcnn_detector() -> KeypointRcnnDetector:
    torch.manual_seed(0)
    model = build_keypoint_rcnn()
    model.roi_heads.detections_per_img = 1
    return KeypointRcnnDetector(model.eval(), KEYPOINTS67, name="keypoint-rcnn:random-weights")


#: Our joint centre → the peer's BODY_25B joint in ``reference/pose2sim-body25b-triangulated.trc``.
REFERENCE_JOINTS = {"RHJC": "RHip", "LHJC": "LHip", "RKJC": "RKnee", "LKJC": "LKnee", "RAJC": "RAnkle",
                    "LAJC": "LAnkle", "RSJC": "RShoulder", "LSJC": "LShoulder", "REJC": "RElbow", "LEJC": "LElbow",
                    "RWJC": "RWrist", "LWJC": "LWrist"}
#: Bones whose length should not change: (proximal, distal) joint-centre suffixes.
BONES = {"thigh": ("HJC", "KJC"), "shank": ("KJC", "AJC"), "upper arm": ("SJC", "EJC"), "forearm": ("EJC", "WJC")}


def reference_joints_world(reference_trc: Path, names: list[str]) -> np.ndarray:
    """The peer's joints (F, N, 3) in the calibration's world frame, metres (its TRC is written Y-up:
    TRC (X, Y, Z) = world (Y, Z, X))."""
    return read_trc(reference_trc).select(names).points[..., [2, 0, 1]]


def joint_agreement_mm(centres: Trajectories, reference_trc: Path) -> dict[str, float]:
    """Median distance (mm) of each of our joint centres to the peer's joint, and ``"all"`` pooled."""
    reference = reference_joints_world(reference_trc, [REFERENCE_JOINTS[n] for n in JOINT_CENTRE_NAMES])
    distance_mm = np.linalg.norm(centres.select(JOINT_CENTRE_NAMES).points - reference, axis=2) * 1000
    medians = {name: float(np.nanmedian(distance_mm[:, k])) for k, name in enumerate(JOINT_CENTRE_NAMES)}
    return {**medians, "all": float(np.nanmedian(distance_mm))}


def bone_lengths(centres: Trajectories) -> dict[str, tuple[float, float]]:
    """{"R thigh": (mean length m, coefficient of variation), …} over the frames where both ends exist."""
    out = {}
    for bone, (a, b) in BONES.items():
        for side in "RL":
            length = np.linalg.norm(centres.marker(side + a) - centres.marker(side + b), axis=1)
            out[f"{side} {bone}"] = (float(np.nanmean(length)), float(np.nanstd(length) / np.nanmean(length)))
    return out


def detect_in_threads(calibration: Path, videos: list[Path], output: Path, workers: int) -> None:
    """The baseline: MediaPipe on ``workers`` cameras at once in threads of this process (as before), each
    camera's people kept as :func:`detect_videos` keeps them, then the same choice of the subject."""
    rig = read_calibration(calibration)
    infos, _ = check_videos(match_videos(videos, rig), rig)

    def one(camera: str) -> tuple[np.ndarray, np.ndarray]:
        spec = DetectorSpec("mediapipe")
        detector = spec.build()
        try:
            return detect_camera(camera, infos[camera], detector, frame_step=spec.frame_step)
        finally:
            detector.close()

    with ThreadPoolExecutor(workers) as pool:
        found = list(pool.map(one, infos))
    keypoints = associate_subject(rig.subset(list(infos)), Candidates(np.stack([k for k, _ in found]),
                                                                      np.stack([b for _, b in found])))
    first = next(iter(infos.values()))
    write_detections(Detections(keypoints, tuple(infos), MEDIAPIPE_KEYPOINTS, first.frame_rate,
                                {"detector": "mediapipe-pose-full", "simulated": False}), output)


def whole_trial(calibration: Path, videos: list[Path], workers: int, *, threads: bool = False,
                ) -> tuple[float, float, Trajectories]:
    """(detection seconds, total seconds, joint centres) of detect → triangulate → joint centres; detection
    by :func:`detect_files` (processes), or with ``threads`` by the baseline :func:`detect_in_threads`."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        started = time.perf_counter()
        if threads:
            detect_in_threads(calibration, videos, out / "d.npz", workers)
        else:
            detect_files(calibration, videos, DetectorSpec("mediapipe"), out / "d.npz", workers=workers)
        detected = time.perf_counter() - started
        triangulate_files(calibration, out / "d.npz", out / "m.trc", method="strategic")
        centres = joint_centres_files(out / "m.trc", out / "jc.trc")
        return detected, time.perf_counter() - started, centres


def run(record: bool, rcnn_frames: int) -> str:
    torch.set_num_threads(2)
    demo = shared_data_dir() / "video" / "pose2sim-demo"
    videos = sorted((demo / "videos").glob("cam0*.mp4"))
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    rows = []
    for video in (videos[0], videos[1]):
        info = probe_video(video)
        decode = decode_fps(video)
        mediapipe = backend_fps(video, lambda: DetectorSpec("mediapipe").build())
        rcnn = backend_fps(video, rcnn_detector, max_frames=rcnn_frames)
        rows.append(f"| {video.name} ({info.codec}, {info.width_px}×{info.height_px}) | {decode:.0f} | "
                    f"{mediapipe:.1f} | {rcnn:.2f} |")
        print(rows[-1], flush=True)
    cores = default_workers()
    start_detection_server()  # as a worker does when it starts: the rows time detection, not its imports
    load_before = os.getloadavg()[0]
    trial = {"1 (this process)": whole_trial(calibration, videos, 1),
             f"{cores}, threads of one process (before)": whole_trial(calibration, videos, cores, threads=True),
             f"{cores}, a process each (now)": whole_trial(calibration, videos, cores)}
    load = os.getloadavg()[0]
    centres = trial[f"{cores}, a process each (now)"][2]
    complete = float(np.isfinite(centres.points).all(axis=(1, 2)).mean())
    agreement = joint_agreement_mm(centres, demo / "reference" / "pose2sim-body25b-triangulated.trc")
    bones = bone_lengths(centres)
    lines = [
        "## Detection (pose2sim demo: 4 real cameras × 100 frames, 60 fps)",
        "",
        f"`anatomocap bench detection --record` on {machine_description()}, {today()}; torch threads 2; load "
        f"average {load_before:.1f} before the whole-trial rows, {load:.1f} at the end of the run (other work "
        "shares these cores); no GPU was available to this session, so there is no GPU figure yet.",
        "",
        "Frames per second per camera, decoding included (decoding alone is the same-run baseline). Keypoint "
        f"R-CNN: 67 keypoints, random weights (none are shipped), one box per frame, {rcnn_frames} frames, "
        "input scaled by the model to 720×1280 for these portrait videos.",
        "",
        "| video | decode only | MediaPipe Pose (full) | Keypoint R-CNN, CPU |",
        "|---|---|---|---|",
        *rows,
        "",
        "Whole trial (MediaPipe → strategic triangulation → joint centres), wall time, the rows one after "
        "another in this run (the detection processes' fork server started before them, as a worker starts "
        "it; a command on files pays its ≈ 2 s of imports once):",
        "",
        "| cameras at a time | detection | whole trial | trial frames/s (4 cameras) |",
        "|---|---|---|---|",
        *(f"| {w} | {d:.1f} s | {t:.1f} s | {100 / t:.1f} |" for w, (d, t, _) in trial.items()),
        "",
        f"Joint centres (MediaPipe's joints, strategic triangulation) in {complete:.0%} of frames. Median distance "
        "to the peer's triangulation of OpenPose BODY_25B (`reference/pose2sim-body25b-triangulated.trc`; another "
        "detector, whose hips in particular are defined differently — not ground truth), mm:",
        "",
        "| " + " | ".join(agreement) + " |",
        "|" + "---|" * len(agreement),
        "| " + " | ".join(f"{v:.0f}" for v in agreement.values()) + " |",
        "",
        "Bone lengths over the trial, mean (coefficient of variation):",
        "",
        "| " + " | ".join(bones) + " |",
        "|" + "---|" * len(bones),
        "| " + " | ".join(f"{m * 1000:.0f} mm ({cv:.1%})" for m, cv in bones.values()) + " |",
    ]
    text = "\n".join(lines)
    print(text)
    if record:
        record_section("detection", text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    parser.add_argument("--rcnn-frames", type=int, default=5)
    args = parser.parse_args()
    run(args.record, args.rcnn_frames)


if __name__ == "__main__":
    main()
