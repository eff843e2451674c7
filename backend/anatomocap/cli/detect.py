"""``anatomocap detect``: videos (or OpenPose JSON folders, or a simulation) → 2D detections, on files."""

from __future__ import annotations

import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from anatomocap.core.detection import DEFAULT_FRAME_STEP
from anatomocap.core.errors import InvalidConfig, InvalidVideo

if TYPE_CHECKING:
    from tqdm import tqdm



class CameraProgress:
    """One tqdm bar per camera, fed by ``progress(camera, done, total)``; silent when not a terminal."""

    def __init__(self, cameras: list[str]) -> None:
        self._bars: dict[str, tqdm] = {}
        self._positions = {camera: i for i, camera in enumerate(cameras)}
        self._lock = threading.Lock()

    def __call__(self, camera: str, done: int, total: int) -> None:
        with self._lock:
            bar = self._bars.get(camera)
            if bar is None:
                from tqdm import tqdm  # loaded by the commands that show progress, not at start-up

                bar = self._bars[camera] = tqdm(total=total, desc=camera, unit="frame", leave=False,
                                                position=self._positions.get(camera, 0),
                                                disable=not sys.stderr.isatty())
            bar.update(done - bar.n)

    def close(self) -> None:
        for bar in self._bars.values():
            bar.close()


Detector = Annotated[str, typer.Option("--detector", help="mediapipe (bundled), rcnn:PATH (a Keypoint R-CNN "
                                                          "checkpoint, optionally rcnn:PATH@SHA256) or, for "
                                                          "detect, simulated:RECORDING")]
Device = Annotated[str, typer.Option("--device", help="cpu or cuda[:N] (the anatomical model)")]
Workers = Annotated[int | None, typer.Option("--workers", help="cameras at once (default: one per core)")]
FrameStep = Annotated[int, typer.Option("--frame-step", help="detect every n-th frame (1 to 10), the frames between "
                                        "interpolated; 1: every frame")]


def detect(
    sources: Annotated[list[Path] | None, typer.Argument(
        help="one video per camera, named like the calibration's cameras (or OpenPose JSON folders "
             "cam01_json, …); none with --detector simulated:…")] = None,
    calibration: Annotated[Path, typer.Option("--calibration", help="calibration .toml or .qca.txt")] = ...,
    output: Annotated[Path, typer.Option("-o", "--output", help="detections .npz")] = ...,
    detector: Detector = "mediapipe",
    device: Device = "cpu",
    workers: Workers = None,
    frame_step: FrameStep = DEFAULT_FRAME_STEP,
    work_dir: Annotated[Path | None, typer.Option("--work-dir", help="keep finished cameras here (a rerun resumes; "
                                                  "default: OUTPUT.parts, removed when done)")] = None,
    frame_rate: Annotated[float | None, typer.Option("--frame-rate", help="frames per second of OpenPose JSON "
                                                     "folders or of a simulation (default 50)")] = None,
    layout: Annotated[str, typer.Option("--layout", help="OpenPose body layout of JSON folders")] = "BODY_25B",
) -> None:
    """2D keypoints with confidences for each camera, written as the detections .npz contract: detected in
    videos (mediapipe, rcnn:PATH), read from OpenPose JSON folders, or simulated from a recording
    (simulated:RECORDING — projected ground truth with detector-like errors, labelled SIMULATED)."""
    from anatomocap.pipeline.detect import (
        default_workers,
        detect_files,
        openpose_detections,
        parse_detector,
        simulate_detections,
    )

    sources = sources or []
    if detector.startswith("simulated:"):
        if sources:
            raise InvalidConfig("the simulator needs no videos: it projects the recording into the calibration's "
                                "cameras", field="sources")
        detections = simulate_detections(calibration, detector.split(":", 1)[1], output,
                                         frame_rate=frame_rate or 50.0)
        typer.echo("SIMULATED detections: a recording projected into the calibration's cameras, not video.")
    elif sources and all(source.is_dir() for source in sources):
        if frame_rate is None:
            raise InvalidConfig("OpenPose JSON folders carry no frame rate: give --frame-rate", field="frame_rate")
        detections = openpose_detections(calibration, sources, output, frame_rate=frame_rate, layout=layout)
    else:
        if not sources:
            raise InvalidVideo("no videos given: one video per camera, named like the calibration's cameras")
        progress = CameraProgress([v.stem for v in sources])
        try:
            spec = parse_detector(detector, device=device, frame_step=frame_step)
            detections = detect_files(calibration, sources, spec, output, work_dir=work_dir,
                                      workers=workers or default_workers(), progress=progress)
        finally:
            progress.close()
    report_detections(output, detections)


def report_detections(output: Path, detections) -> None:
    import numpy as np

    seen = np.isfinite(detections.keypoints[..., 0])
    typer.echo(f"{output}: {len(detections.camera_names)} cameras × {detections.keypoints.shape[1]} frames × "
               f"{len(detections.keypoint_names)} keypoints ({detections.metadata['detector']}); "
               f"{seen.mean():.1%} of keypoints detected")
    for warning in detections.metadata.get("warnings", []):
        typer.echo(f"warning: {warning}", err=True)
