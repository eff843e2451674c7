"""The ``detect`` stage: uploaded 2D detections are checked against the calibration; otherwise the trial's
videos are detected (``pipeline.detect``) with the job's detector — the bundled MediaPipe Pose or a lab's
registered Keypoint R-CNN model — cameras already finished by an earlier attempt being kept."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from anatomocap.core.errors import AnatomocapError
from anatomocap.core.extras import require_torch
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.pipeline.detect import DetectorSpec, default_workers, detect_videos
from anatomocap.services.choices import MEDIAPIPE, SYNC_NONE, detector_of
from anatomocap.services.detection_progress import DetectionPace
from anatomocap.services.errors import Conflict, renamed_error
from anatomocap.services.stages import base
from anatomocap.services.stages.base import DETECTIONS, DETECTOR_MODEL, VIDEO_PREFIX
from anatomocap.services.storage import Storage

#: The stage's progress weight when it detects from video (not uploaded detections): about 90 % of a default
#: job, as measured (the pose2sim demo trial: detection 7.7 s of 7.9 s of stages, docs/benchmarks.md; with
#: kinematics, IK at 7 ms per frame against detection's ≈ 65 ms per frame of 4 cameras on 2 cores).
VIDEO_WEIGHT = 100.0


def camera_video_name(camera: str) -> str:
    """How problems name a camera's stored video (never by its storage file name)."""
    return f"the video of camera {camera}"


def _config(job_config: dict[str, Any], _inputs: base.StageInputs) -> dict[str, Any]:
    """The detector and its frame step (``DetectorSpec.frame_step``; 1 for jobs made before it was stored,
    which detected every frame); ``synchronised: False`` when the job synchronises the cameras (videos of
    different lengths and rates then accepted)."""
    unsynchronised = job_config.get("sync", {}).get("choice", SYNC_NONE) != SYNC_NONE
    return {"detector": detector_of(job_config), "frame_step": job_config.get("detect", {}).get("frame_step", 1),
            **({"synchronised": False} if unsynchronised else {})}


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    """The uploaded detections, else the videos and the pinned detector model; and the calibration."""
    uploaded = inputs.upload(DETECTIONS, "detections")
    files = {DETECTIONS: uploaded} if uploaded is not None else {**inputs.videos(), **inputs.model(DETECTOR_MODEL)}
    inputs.calibration()
    return files


def detection_spec(plan: base.StagePlan, storage: Storage) -> DetectorSpec:
    """The detector of a detect plan: MediaPipe, or the pinned model on the GPU when there is one; the plan's
    frame step."""
    model = plan.files.get(DETECTOR_MODEL)
    if model is None:
        return DetectorSpec(MEDIAPIPE, frame_step=plan.config["frame_step"])
    require_torch("the anatomical detector")
    import torch

    device = "cuda" if torch.cuda.is_available() else "cpu"
    return DetectorSpec("rcnn", checkpoint=storage.local_path(model.key), sha256=model.checksum, device=device,
                        batch_size=8 if device == "cuda" else 1, frame_step=plan.config["frame_step"])


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    if DETECTIONS in plan.files:
        read_detections(storage.local_path(plan.files[DETECTIONS].key)).for_rig(plan.rig)
        progress(1.0)
        return []
    videos = {file.meta["camera"]: storage.local_path(file.key) for name, file in plan.files.items()
              if name.startswith(VIDEO_PREFIX)}
    if not videos:
        raise Conflict(f"trial {plan.trial_id} has no detections and no videos",
                       problem_type="missing-inputs", trial_id=plan.trial_id)
    pace = DetectionPace([camera for camera in plan.rig.names if camera in videos])

    def camera_progress(camera: str, done: int, total: int) -> None:
        pace.update(camera, done, total)
        progress(pace.fraction(), pace.document())

    checksums = {file.meta["camera"]: file.checksum for name, file in plan.files.items()
                 if name.startswith(VIDEO_PREFIX)}
    work = storage.work_folder(plan.folder)
    try:
        detections = detect_videos(plan.rig, videos, detection_spec(plan, storage), work, workers=default_workers(),
                                   progress=camera_progress, checksums=checksums,
                                   synchronised=plan.config.get("synchronised", True))
    except AnatomocapError as exc:
        # The job's problem names the cameras, never the storage files their videos are kept in.
        raise renamed_error(exc, {path: camera_video_name(camera) for camera, path in videos.items()}) from None
    path = folder / "detections.npz"
    write_detections(detections, path)
    storage.remove_work_folder(plan.folder)
    return [base.OutputFile(DETECTIONS, path, "application/octet-stream",
                       {"detector": detections.metadata["detector"], "simulated": False,
                        "warnings": detections.metadata["warnings"]})]


STAGE = base.Stage("detect", requires=(), weight=1.0, config=_config, inputs=_inputs, compute=_compute)
