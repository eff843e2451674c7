"""Detection throughput on the real four-camera trial (pose2sim demo: 100 frames per camera at 60 fps,
1080/1088×1920, cam02 VP9, the others H.264).

Figures, each against a baseline measured in the same run:

- decoding alone (OpenCV/FFmpeg), frames per second per camera: the floor under every backend;
- MediaPipe Pose (full model) per camera, decoding included;
- the anatomical Keypoint R-CNN (67 keypoints) on the CPU per camera, decoding included. No trained
  weights are shipped, so the model has random weights; to cost what a trained model costs on a frame
  with one person, its keypoint head is limited to one box per frame (``detections_per_img = 1``);
- the whole trial (4 cameras → detections → strategic triangulation → joint centres) with 1 and with 2
  cameras at a time.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import torch

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn
from anatomocap.core.detection.rcnn_detector import KeypointRcnnDetector
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.detect import DetectorSpec, detect_camera, detect_files
from anatomocap.io.video import probe_video, read_frames
from anatomocap.pipeline import joint_centres_files, triangulate_files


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


def whole_trial_s(calibration: Path, videos: list[Path], workers: int) -> tuple[float, float]:
    """(detection seconds, total seconds) of detect → triangulate → joint centres on the demo trial."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        started = time.perf_counter()
        detect_files(calibration, videos, DetectorSpec("mediapipe"), out / "d.npz", workers=workers)
        detected = time.perf_counter() - started
        triangulate_files(calibration, out / "d.npz", out / "m.trc")
        joint_centres_files(out / "m.trc", out / "jc.trc")
        return detected, time.perf_counter() - started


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
    trial = {workers: whole_trial_s(calibration, videos, workers) for workers in (1, 2)}
    load = os.getloadavg()[0]
    lines = [
        "## Detection (pose2sim demo: 4 real cameras × 100 frames, 60 fps)",
        "",
        f"`anatomocap bench detection --record` on {machine_description()}, {today()}; torch threads 2; load "
        f"average {load:.1f} at the end of the run (other work shares these cores); no GPU was available to "
        "this session, so there is no GPU figure yet.",
        "",
        "Frames per second per camera, decoding included (decoding alone is the same-run baseline). Keypoint "
        f"R-CNN: 67 keypoints, random weights (none are shipped), one box per frame, {rcnn_frames} frames, "
        "input scaled by the model to 720×1280 for these portrait videos.",
        "",
        "| video | decode only | MediaPipe Pose (full) | Keypoint R-CNN, CPU |",
        "|---|---|---|---|",
        *rows,
        "",
        "Whole trial (MediaPipe → strategic triangulation → joint centres), wall time:",
        "",
        "| cameras at a time | detection | whole trial | trial frames/s (4 cameras) |",
        "|---|---|---|---|",
        *(f"| {w} | {d:.1f} s | {t:.1f} s | {100 / t:.1f} |" for w, (d, t) in trial.items()),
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
