"""``anatomocap detect`` (videos → 2D detections) and ``anatomocap process`` (a trial folder → detections,
markers, joint centres and a quality report), on files, without the server."""

from __future__ import annotations

import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from anatomocap.core.errors import InvalidConfig, InvalidVideo

if TYPE_CHECKING:
    from tqdm import tqdm

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")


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


def detect(
    sources: Annotated[list[Path] | None, typer.Argument(
        help="one video per camera, named like the calibration's cameras (or OpenPose JSON folders "
             "cam01_json, …); none with --detector simulated:…")] = None,
    calibration: Annotated[Path, typer.Option("--calibration", help="calibration .toml or .qca.txt")] = ...,
    output: Annotated[Path, typer.Option("-o", "--output", help="detections .npz")] = ...,
    detector: Detector = "mediapipe",
    device: Device = "cpu",
    workers: Workers = None,
    work_dir: Annotated[Path | None, typer.Option("--work-dir", help="keep finished cameras here (a rerun resumes; "
                                                  "default: OUTPUT.parts, removed when done)")] = None,
    frame_rate: Annotated[float | None, typer.Option("--frame-rate", help="frames per second of OpenPose JSON "
                                                     "folders or of a simulation (default 50)")] = None,
    layout: Annotated[str, typer.Option("--layout", help="OpenPose body layout of JSON folders")] = "BODY_25B",
) -> None:
    """2D keypoints with confidences for each camera, written as the detections .npz contract: detected in
    videos (mediapipe, rcnn:PATH), read from OpenPose JSON folders, or simulated from a recording
    (simulated:RECORDING — projected ground truth with detector-like errors, labelled SIMULATED)."""
    from anatomocap.detect import (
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
            detections = detect_files(calibration, sources, parse_detector(detector, device=device), output,
                                      work_dir=work_dir, workers=workers or default_workers(), progress=progress)
        finally:
            progress.close()
    _report_detections(output, detections)


def _report_detections(output: Path, detections) -> None:
    import numpy as np

    seen = np.isfinite(detections.keypoints[..., 0])
    typer.echo(f"{output}: {len(detections.camera_names)} cameras × {detections.keypoints.shape[1]} frames × "
               f"{len(detections.keypoint_names)} keypoints ({detections.metadata['detector']}); "
               f"{seen.mean():.1%} of keypoints detected")
    for warning in detections.metadata.get("warnings", []):
        typer.echo(f"warning: {warning}", err=True)


def _find(folder: Path, what: str, suffixes: tuple[str, ...]) -> list[Path]:
    found = []
    for place in (folder, folder / what):
        if place.is_dir():
            found += sorted(p for p in place.iterdir() if p.is_file() and p.name.lower().endswith(suffixes))
    return found


def find_trial_files(folder: Path, calibration: Path | None) -> tuple[Path, list[Path]]:
    """The calibration and the videos of a trial folder (in it or in its ``calibration/`` and ``videos/``).

    Raises:
        InvalidVideo: no videos. InvalidConfig: no calibration file, or several and none chosen.
    """
    videos = _find(folder, "videos", VIDEO_SUFFIXES)
    if not videos:
        raise InvalidVideo(f"{folder}: no videos ({', '.join(VIDEO_SUFFIXES)}) in it or in {folder / 'videos'}",
                           source=str(folder))
    if calibration is None:
        candidates = _find(folder, "calibration", (".toml", ".qca.txt"))
        if len(candidates) != 1:
            listed = ": " + ", ".join(p.name for p in candidates) if candidates else ""
            raise InvalidConfig(f"{folder}: {len(candidates) or 'no'} calibration files (.toml, .qca.txt) found"
                                f"{listed}; choose one with --calibration", field="calibration")
        calibration = candidates[0]
    return calibration, videos


def process(
    folder: Annotated[Path, typer.Argument(help="trial folder: videos (and a calibration) in it or in videos/, "
                                                 "calibration/")],
    output: Annotated[Path, typer.Option("-o", "--output", help="folder for the results")],
    calibration: Annotated[Path | None, typer.Option("--calibration", help="calibration file (default: the one "
                                                     "in the folder)")] = None,
    detector: Detector = "mediapipe",
    device: Device = "cpu",
    workers: Workers = None,
    method: Annotated[str, typer.Option("--method", help="strategic, weighted or temporal")] = "strategic",
    augment: Annotated[str, typer.Option("--augment", help="auto: anatomical markers from wild keypoints with "
                                         "OpenCap's augmenter when --height-m and --mass-kg are given; yes: "
                                         "require it; no: never")] = "auto",
    height_m: Annotated[float | None, typer.Option("--height-m", help="the subject's height (augment)")] = None,
    mass_kg: Annotated[float | None, typer.Option("--mass-kg", help="the subject's mass (augment)")] = None,
    kinematics: Annotated[bool, typer.Option("--kinematics", help="then OpenSim scaling and IK into "
                                             "OUT/kinematics/ (needs --height-m and --mass-kg)")] = False,
    static: Annotated[Path | None, typer.Option("--static", help="static trial's markers for --kinematics "
                                                "(default: the trial's stillest standing window)")] = None,
) -> None:
    """One shot: detect → triangulate → (augment) → joint centres → (kinematics) → report, on a folder of
    per-camera videos."""
    import numpy as np

    from anatomocap.detect import default_workers, detect_files, parse_detector
    from anatomocap.pipeline import triangulate_files

    if augment not in ("auto", "yes", "no"):
        raise InvalidConfig(f"--augment must be auto, yes or no, not {augment!r}", field="augment")
    if augment == "yes":
        from anatomocap.core.augmentation.opencap import check_subject

        check_subject(height_m, mass_kg)
    if kinematics:
        from anatomocap.core.kinematics import Subject

        subject = Subject(height_m, mass_kg)
    calibration, videos = find_trial_files(folder, calibration)
    spec = parse_detector(detector, device=device)
    output.mkdir(parents=True, exist_ok=True)
    progress = CameraProgress([v.stem for v in videos])
    try:
        detections = detect_files(calibration, videos, spec, output / "detections.npz",
                                  workers=workers or default_workers(), progress=progress)
    finally:
        progress.close()
    _report_detections(output / "detections.npz", detections)
    markers = output / "markers.trc"
    reconstruction, quality = triangulate_files(calibration, output / "detections.npz", markers, method=method,
                                                report_path=output / "quality.json")
    overall = quality.quality.overall
    centres = _augment_or_joint_centres(reconstruction.markers, markers, output, augment, height_m, mass_kg)
    typer.echo(f"{markers}: {reconstruction.markers.n_frames} frames × {len(reconstruction.markers.names)} "
               f"keypoints ({method}); {overall.reconstructed / max(overall.n_samples, 1):.1%} reconstructed")
    complete = np.isfinite(centres.points).all(axis=(1, 2)).mean()
    typer.echo(f"{output / 'joint-centres.trc'}: {len(centres.names)} joint centres, all present in "
               f"{complete:.1%} of frames")
    note = centres.metadata.get("joint_centres", {}).get("note")
    if note:
        typer.echo(f"note: {note}")
    if kinematics:
        from anatomocap.kinematics.run import kinematics_files

        augmented = output / "markers-augmented.trc"
        paths = kinematics_files(augmented if augmented.is_file() else markers, output / "kinematics",
                                 subject, static_path=static,
                                 marker_set="lstm" if augmented.is_file() else "auto")
        typer.echo(f"{paths['ik_mot']}: joint angles; {paths['summary']}: summary and gait report")


def _augment_or_joint_centres(keypoints, markers_path: Path, output: Path, augment: str, height_m, mass_kg):
    """The augment stage when it applies (wild keypoints, or asked), then the joint centres."""
    import numpy as np

    from anatomocap.augmentation_files import augment_files, is_wild
    from anatomocap.pipeline import joint_centres_files

    wanted = augment == "yes" or (augment == "auto" and is_wild(keypoints) and None not in (height_m, mass_kg))
    if not wanted:
        if augment == "auto" and is_wild(keypoints):
            typer.echo("note: give --height-m and --mass-kg to add anatomical markers (OpenCap's augmenter)")
        return joint_centres_files(markers_path, output / "joint-centres.trc")
    result = augment_files(markers_path, output / "markers-augmented.trc", height_m=height_m, mass_kg=mass_kg,
                           joint_centres_path=output / "joint-centres.trc")
    augmented = result.augmented
    coverage = np.isfinite(augmented.markers.select(augmented.augmented_names).points).all(axis=(1, 2)).mean()
    typer.echo(f"{output / 'markers-augmented.trc'}: {len(augmented.augmented_names)} markers augmented by "
               f"{augmented.model} in {coverage:.1%} of frames")
    return result.joint_centres
