"""Processing a trial: the job configuration, and each pipeline stage on stored inputs and outputs.

Stages, in order (DESIGN.md "One trial through the pipeline"): ``detect`` (uploaded 2D detections are
checked against the calibration; otherwise the trial's videos are detected with the job's detector, the
bundled MediaPipe Pose or a lab's registered Keypoint R-CNN model, cameras already finished by an earlier
attempt being kept), ``triangulate`` (strategic or weighted, ALGORITHMS.md §3), ``joint_centres``
(§4), ``kinematics`` (OpenSim scaling and IK with a gait report, ``services.kinematics``; only when asked
for), ``report`` (quality figures and, with ground truth, the error report of §5, with plots) and
``export`` (markers and joint centres as JSON, TRC, C3D and CSV).

A stage's outputs are keyed by (trial, stage, config hash, inputs hash): the hash of the part of the job's
configuration the stage uses, and of the checksums of the files it reads. A stage is run in three steps
so that no database transaction stays open during the computation:

1. :func:`plan_stage` (database): the stage's inputs, its key, and the outputs already stored under that
   key, if any (then the work is skipped);
2. :func:`compute_stage` (no database): read the inputs from storage, run the core, write the output files
   into a scratch folder;
3. :func:`record_outputs` (database, caller commits): move the files into storage atomically and add their
   ``Artifact`` rows, in the caller's transaction (with the job's own update), so a stage's outputs appear
   all at once or not at all.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from anatomocap.augmentation_files import augmented_joint_centres
from anatomocap.core.calibration.coverage import coverage_summary, uncovered_points
from anatomocap.core.calibration.frames import frame_ranges
from anatomocap.core.camera import Rig
from anatomocap.core.errors import AnatomocapError, InvalidConfig
from anatomocap.core.evaluation.report import trial_report
from anatomocap.core.joint_centres import PRESETS as JOINT_CENTRE_PRESETS
from anatomocap.core.joint_centres import JointCentreConfig, joint_centres_from
from anatomocap.core.kinematics import PRESETS as KINEMATICS_PRESETS
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.triangulation import METHODS, PRESETS, TEMPORAL_PRESETS, StrategicConfig, TemporalConfig
from anatomocap.db.models import Artifact, Calibration, Camera, DetectorModel, Job, Trial, Video
from anatomocap.detect import DetectorSpec, default_workers, detect_videos
from anatomocap.io._files import atomic_path
from anatomocap.io.csv_markers import read_markers_csv
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.io.filled_runs import FILLED_KEY
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.markers import write_markers
from anatomocap.io.markers_f32 import markers_f32_bytes
from anatomocap.io.report_files import write_report_json, write_report_plots
from anatomocap.pipeline import align_ground_truth, exposure_timed
from anatomocap.services import augmentation
from anatomocap.services.calibrations import core_rig, recorded_timing_and_coverage
from anatomocap.services.detection_progress import DetectionPace
from anatomocap.services.errors import Conflict, ServiceError, renamed_error
from anatomocap.services.storage import Storage

STAGES = ("detect", "triangulate", "augment", "joint_centres", "kinematics", "report", "export")
#: The stages of a request that names none: kinematics needs the subject's height and mass, so it is asked for.
DEFAULT_STAGES = tuple(s for s in STAGES if s != "kinematics")
#: The stages each stage needs the outputs of (added to a job that asks for a stage without them).
REQUIRES: dict[str, tuple[str, ...]] = {
    "detect": (),
    "triangulate": ("detect",),
    "augment": ("triangulate",),
    "joint_centres": ("triangulate",),
    "kinematics": ("augment",),
    "report": ("triangulate",),
    "export": ("triangulate",),
}
#: Share of a job's progress bar per stage (relative; normalised over the job's stages).
STAGE_WEIGHTS = {"detect": 1.0, "triangulate": 6.0, "augment": 1.0, "joint_centres": 1.0, "kinematics": 3.0,
                 "report": 3.0, "export": 1.0, "calibrate": 1.0, "train": 1.0}
#: The detect stage's weight when it detects from video (not uploaded detections): about 90 % of a default
#: job, as measured (the pose2sim demo trial: detection 7.7 s of 7.9 s of stages, docs/benchmarks.md; with
#: kinematics, IK at 7 ms per frame against detection's ≈ 65 ms per frame of 4 cameras on 2 cores).
VIDEO_DETECT_WEIGHT = 100.0
#: Export formats; ``f32`` is the compact columnar binary the review page reads (``anatomocap.io.markers_f32``).
EXPORT_FORMATS = ("json", "f32", "trc", "c3d", "csv")
MEDIA_TYPES = {
    "json": "application/json",
    "trc": "text/plain; charset=utf-8",
    "csv": "text/csv; charset=utf-8",
    "c3d": "application/octet-stream",
    "f32": "application/octet-stream",
    "png": "image/png",
}
#: Artifact stage of uploaded inputs; kinds of the inputs.
UPLOAD_STAGE = "upload"
DETECTIONS = "detections"
GROUND_TRUTH = "ground_truth"
MARKERS = "markers"
JOINT_CENTRES = "joint_centres"
REPORT = "report"
MARKERS_JSON_FORMAT = "anatomocap-markers"
#: Detectors of the detect stage: the bundled one, or ``model:<id>`` of a registered detector model.
MEDIAPIPE = "mediapipe"
MODEL_PREFIX = "model:"

class Progress(Protocol):
    """A stage's progress callback: ``fraction`` of the stage done in [0, 1], and for detection from video
    the per-camera ``detail`` (``services.detection_progress``); it may raise to stop the stage."""

    def __call__(self, fraction: float, detail: dict[str, Any] | None = None) -> None: ...


def problem_document(exc: AnatomocapError | ServiceError, **context: Any) -> dict[str, Any]:
    """The RFC 9457 document a failed job stores (``type``, ``title``, ``detail``, fields, ``context``)."""
    return {"type": exc.type, "title": exc.title, "detail": exc.detail, **exc.fields, **context}


def expand_stages(requested: Iterable[str]) -> tuple[str, ...]:
    """The requested stages with the stages they need, in pipeline order.

    Raises:
        InvalidConfig: an unknown stage, or none.
    """
    wanted: set[str] = set()
    pending = list(requested)
    unknown = sorted({s for s in pending if s not in REQUIRES})
    if unknown:
        raise InvalidConfig(f"unknown stages {unknown}; known: {list(STAGES)}", field="stages",
                            unknown=unknown)
    if not pending:
        raise InvalidConfig("a job needs at least one stage", field="stages")
    while pending:
        stage = pending.pop()
        if stage not in wanted:
            wanted.add(stage)
            pending.extend(REQUIRES[stage])
    return tuple(s for s in STAGES if s in wanted)


@dataclass(frozen=True)
class ProcessOptions:
    """What a process request asks for (the scientific parameters of the job).

    Attributes:
        stages: stages to run (the stages they need are added).
        method: ``strategic`` (paper §III-D), ``weighted`` (all cameras, eq. 2) or ``temporal`` (strategic,
            then the temporal model of docs/temporal-model.md).
        preset: the triangulation preset (``paper``); ``triangulation`` overrides its fields.
        temporal: ``temporal`` only: overrides of the ``robust-smoother`` preset's fields.
        joint_centre_preset: ``c-motion`` (the paper's) or ``bell-1990-abstract``; ``joint_centres``
            overrides its coefficients.
        time_offset_s: added to each video frame's time to find the ground truth (trigger delay plus half
            the exposure, paper §III-B.1), seconds.
        export_formats: formats the export stage writes; ``y_up``: TRC in OpenSim's Y-up axes.
        detector: for detection from video: ``mediapipe`` (bundled) or ``model:<id>`` (a registered detector
            model of the trial's lab, pinned by its checksum when the job is created).
        detect_queue: the queue detection from video is sent to (the deployment's ``detect_queue`` setting).
        augment: ``auto`` (augment wild keypoints when the subject has height and mass), ``yes``, ``no``
            (``services/augmentation.py``).
        augmenter: ``default`` (the lab's default augmenter model, else OpenCap's), ``opencap`` or
            ``model:<id>`` (a registered augmenter model of the lab, pinned by its checksum when the job is
            created).
    """

    stages: tuple[str, ...] = DEFAULT_STAGES
    method: str = "strategic"
    preset: str = "paper"
    triangulation: Mapping[str, Any] = field(default_factory=dict)
    temporal: Mapping[str, Any] = field(default_factory=dict)
    joint_centre_preset: str = "c-motion"
    joint_centres: Mapping[str, Any] = field(default_factory=dict)
    time_offset_s: float = 0.0
    export_formats: tuple[str, ...] = EXPORT_FORMATS
    y_up: bool = False
    detector: str = MEDIAPIPE
    detect_queue: str = "gpu"
    augment: str = "auto"
    augmenter: str = "default"


def job_config(options: ProcessOptions) -> dict[str, Any]:
    """The complete, validated configuration snapshot of a job (every parameter spelled out).

    Raises:
        InvalidConfig: an unknown stage, method, preset, parameter or export format, or a value out of range.
    """
    if options.method not in METHODS:
        raise InvalidConfig(f"unknown method {options.method!r}; known: {list(METHODS)}", field="method")
    if options.preset not in PRESETS:
        raise InvalidConfig(f"unknown preset {options.preset!r}; known: {sorted(PRESETS)}", field="preset")
    triangulation = StrategicConfig.from_dict({**PRESETS[options.preset].to_dict(), **options.triangulation})
    if options.temporal and options.method != "temporal":
        raise InvalidConfig("temporal model parameters apply to the temporal method only", field="temporal")
    temporal = TemporalConfig.from_dict({**TEMPORAL_PRESETS["robust-smoother"].to_dict(), **options.temporal})
    if options.joint_centre_preset not in JOINT_CENTRE_PRESETS:
        raise InvalidConfig(f"unknown joint-centre preset {options.joint_centre_preset!r}; known: "
                            f"{sorted(JOINT_CENTRE_PRESETS)}", field="joint_centre_preset")
    base = JOINT_CENTRE_PRESETS[options.joint_centre_preset].to_dict()
    unknown = sorted(set(options.joint_centres) - set(base))
    if unknown:
        raise InvalidConfig(f"unknown joint-centre parameters {unknown}; known: {sorted(base)}",
                            field="joint_centres", unknown=unknown)
    centres = JointCentreConfig(**{**base, **options.joint_centres})
    formats = [f for f in EXPORT_FORMATS if f in options.export_formats]
    unknown = sorted(set(options.export_formats) - set(EXPORT_FORMATS))
    if unknown or not formats:
        raise InvalidConfig(f"export formats must be some of {list(EXPORT_FORMATS)}, got "
                            f"{list(options.export_formats)}", field="export_formats")
    if not math.isfinite(options.time_offset_s):
        raise InvalidConfig("time_offset_s must be finite", field="time_offset_s")
    if options.detect_queue not in ("gpu", "cpu"):
        raise InvalidConfig(f"unknown detection queue {options.detect_queue!r}", field="detect_queue")
    if options.detector != MEDIAPIPE and not (options.detector.startswith(MODEL_PREFIX)
                                              and options.detector[len(MODEL_PREFIX):].isdigit()):
        raise InvalidConfig(f"unknown detector {options.detector!r}: use 'mediapipe' or 'model:<id>' of a "
                            f"registered detector model", field="detector")
    if options.augmenter not in (DEFAULT_AUGMENTER, OPENCAP) and not (
            options.augmenter.startswith(MODEL_PREFIX) and options.augmenter[len(MODEL_PREFIX):].isdigit()):
        raise InvalidConfig(f"unknown augmenter {options.augmenter!r}: use 'default', 'opencap' or 'model:<id>' "
                            f"of a registered augmenter model", field="augmenter")
    return {
        "stages": list(expand_stages(options.stages)),
        "method": options.method,
        "preset": options.preset,
        "triangulation": triangulation.to_dict(),
        **({"temporal": temporal.to_dict()} if options.method == "temporal" else {}),
        "joint_centres": {"preset": options.joint_centre_preset, **centres.to_dict()},
        "report": {"time_offset_s": float(options.time_offset_s)},
        "export": {"formats": formats, "y_up": bool(options.y_up)},
        "detect": {"detector": options.detector, "queue": options.detect_queue},
        "augment": augmentation.check_mode(options.augment),
        "augmenter": options.augmenter,
        "kinematics": {"marker_set": "auto", **KINEMATICS_PRESETS["default"].to_dict()},
    }


def canonical_hash(value: Any) -> str:
    """SHA-256 of the canonical JSON of ``value`` (sorted keys, no spaces)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def current_inputs(db: Session, trial: Trial) -> dict[str, Any]:
    """The trial's inputs now: calibration, detections, ground truth (id and checksum) and videos."""

    def upload(kind: str) -> dict[str, Any] | None:
        artifact = db.scalar(select(Artifact).where(Artifact.trial_id == trial.id,
                                                    Artifact.stage == UPLOAD_STAGE, Artifact.kind == kind))
        return None if artifact is None else {"artifact_id": artifact.id, "checksum": artifact.checksum}

    videos = db.execute(select(Video.camera_id, Video.checksum).where(Video.trial_id == trial.id)
                        .order_by(Video.camera_id)).all()
    return {
        "calibration": {"id": trial.calibration_id, "checksum": trial.calibration.checksum},
        DETECTIONS: upload(DETECTIONS),
        GROUND_TRUTH: upload(GROUND_TRUTH),
        "videos": {str(camera_id): checksum for camera_id, checksum in videos},
    }


@dataclass(frozen=True)
class InputFile:
    """A stored file a stage reads: storage key, checksum and the metadata recorded with it."""

    key: str
    checksum: str
    meta: dict[str, Any]


@dataclass(frozen=True)
class StagePlan:
    """What a stage of a job will read and under which key it stores its outputs.

    ``done`` holds the outputs ({kind: artifact id}) already stored under the key: the stage is skipped.
    """

    job_id: int
    trial_id: int
    stage: str
    config: dict[str, Any]
    files: dict[str, InputFile]
    config_hash: str
    inputs_hash: str
    rig: Rig | None = None
    has_videos: bool = False
    done: dict[str, int] | None = None
    calibration_quality: dict[str, Any] | None = None

    @property
    def folder(self) -> str:
        return f"trials/{self.trial_id}/{self.stage}/{self.config_hash[:16]}-{self.inputs_hash[:16]}"


@dataclass(frozen=True)
class OutputFile:
    """A file a stage wrote into its scratch folder."""

    kind: str
    path: Path
    content_type: str
    meta: dict[str, Any] = field(default_factory=dict)


def _input(db: Session, artifact_id: int | None, checksum: str | None, what: str, job: Job) -> InputFile:
    artifact = db.get(Artifact, artifact_id) if artifact_id is not None else None
    if artifact is None or artifact.trial_id != job.trial_id or artifact.checksum != checksum:
        raise Conflict(f"the {what} of trial {job.trial_id} changed or was removed after job {job.id} was "
                       "created; process the trial again", problem_type="inputs-changed", input=what)
    return InputFile(artifact.path, artifact.checksum, dict(artifact.meta))


def _stage_config(config: dict[str, Any], stage: str) -> dict[str, Any]:
    if stage == "triangulate":
        return {key: config[key] for key in ("method", "triangulation", "temporal") if key in config}
    if stage == "joint_centres":
        return {"joint_centres": config["joint_centres"]}
    if stage == "report":
        return {**{key: config[key] for key in ("method", "triangulation", "temporal", "joint_centres", "report")
                   if key in config}, "detector": detector_label(config)}
    if stage == "augment":
        return {"augment": config.get("augment", "auto"), "augmenter": augmenter_label(config)}
    if stage == "export":
        return {"export": config["export"]}
    if stage == "detect":
        return {"detector": config.get("detect", {}).get("detector", MEDIAPIPE)}
    if stage == "kinematics":
        return {"kinematics": config.get("kinematics", {})}
    return {}


def augmenter_label(config: dict[str, Any]) -> str:
    """``opencap`` or ``model:ID``: the augmenter a job uses (``default`` is resolved when the job is created)."""
    model = config["inputs"].get(AUGMENTER_MODEL)
    return OPENCAP if model is None else f"{MODEL_PREFIX}{model['id']}"


def detector_label(config: dict[str, Any]) -> str:
    """``uploaded`` for a job of uploaded detections, else its detector (``mediapipe``, ``model:ID``)."""
    if config["inputs"][DETECTIONS] is not None:
        return "uploaded"
    return config.get("detect", {}).get("detector", MEDIAPIPE)


def plan_stage(db: Session, job: Job, stage: str) -> StagePlan:
    """The plan of ``stage`` for ``job`` (inputs pinned by the job; outputs of its earlier stages).

    Raises:
        Conflict: an input the job was created with has been replaced (``inputs-changed``), or an earlier
            stage's output is missing (``stage-outputs-missing``).
    """
    config = job.config
    pinned = config["inputs"]
    outputs = job.outputs or {}
    files: dict[str, InputFile] = {}

    def earlier(kind: str) -> InputFile:
        artifact = db.get(Artifact, outputs[kind]) if kind in outputs else None
        if artifact is None:
            raise Conflict(f"job {job.id}: the {kind} output of an earlier stage is missing",
                           problem_type="stage-outputs-missing", kind=kind)
        return InputFile(artifact.path, artifact.checksum, dict(artifact.meta))

    rig = quality = None
    if stage in ("detect", "triangulate") and pinned[DETECTIONS] is not None:
        files[DETECTIONS] = _input(db, pinned[DETECTIONS]["artifact_id"], pinned[DETECTIONS]["checksum"],
                                   "detections", job)
    elif stage == "detect":
        files.update(_video_inputs(db, job))
    elif stage == "triangulate":
        files[DETECTIONS] = earlier(DETECTIONS)
    if stage in ("detect", "triangulate"):
        calibration = db.get(Calibration, pinned["calibration"]["id"])
        if calibration is None or calibration.checksum != pinned["calibration"]["checksum"]:
            raise Conflict(f"the calibration of trial {job.trial_id} changed after job {job.id} was created",
                           problem_type="inputs-changed", input="calibration")
        rig, quality = core_rig(calibration), dict(calibration.quality or {})
    if stage in ("augment", "joint_centres", "report", "export"):
        files[MARKERS] = earlier(MARKERS)
    if stage == "report" and augmentation.AUGMENTATION in outputs:
        files[augmentation.AUGMENTATION] = earlier(augmentation.AUGMENTATION)
    if stage == "report" and pinned[GROUND_TRUTH] is not None:
        truth = pinned[GROUND_TRUTH]
        files[GROUND_TRUTH] = _input(db, truth["artifact_id"], truth["checksum"], "ground truth", job)
    if stage == "export" and JOINT_CENTRES in outputs:
        files[JOINT_CENTRES] = earlier(JOINT_CENTRES)
    stage_config = _stage_config(config, stage)
    if stage == "augment":
        stage_config["subject"] = augmentation.subject_measurements(db, job.trial_id)
        files.update(_pinned_model(db, job, AUGMENTER_MODEL))
    if stage == "kinematics":
        from anatomocap.services.kinematics import kinematics_inputs

        files[MARKERS] = earlier(MARKERS)
        extra_files, stage_config["subject"] = kinematics_inputs(db, job)
        files.update(extra_files)
    config_hash = canonical_hash(stage_config)
    inputs_hash = canonical_hash({
        "calibration": pinned["calibration"]["checksum"] if rig is not None else None,
        **{name: file.checksum for name, file in files.items()},
    })
    plan = StagePlan(job.id, job.trial_id, stage, stage_config, files, config_hash, inputs_hash, rig,
                     bool(pinned["videos"]), calibration_quality=quality)
    if stage == "detect" and DETECTIONS in files:
        return plan
    existing = db.scalars(select(Artifact).where(
        Artifact.trial_id == job.trial_id, Artifact.stage == stage, Artifact.config_hash == config_hash,
        Artifact.inputs_hash == inputs_hash)).all()
    if existing:
        return replace(plan, done={a.kind: a.id for a in existing})
    return plan


VIDEO_PREFIX = "video:"
DETECTOR_MODEL = "detector_model"
AUGMENTER_MODEL = "augmenter_model"
DEFAULT_AUGMENTER = "default"
OPENCAP = "opencap"


def _pinned_model(db: Session, job: Job, key: str) -> dict[str, InputFile]:
    """{key: the pinned model's file} when the job pins a registered model under ``key``, else {}.

    Raises:
        Conflict: the model changed, was removed or disabled after the job was created (``inputs-changed``).
    """
    model = job.config["inputs"].get(key)
    if model is None:
        return {}
    row = db.get(DetectorModel, model["id"])
    if row is None or row.checksum != model["checksum"] or not row.is_enabled:
        raise Conflict(f"{key.replace('_', ' ')} {model['id']} was changed, removed or disabled after job {job.id} "
                       "was created", problem_type="inputs-changed", input=key)
    return {key: InputFile(row.path, row.checksum, {"name": row.name})}


def _video_inputs(db: Session, job: Job) -> dict[str, InputFile]:
    """The job's videos ({``video:<camera>``: file}) and, for ``model:<id>``, the pinned detector model.

    Raises:
        Conflict: a video or the detector model changed after the job was created (``inputs-changed``).
    """
    pinned = job.config["inputs"]
    files: dict[str, InputFile] = {}
    videos = {str(v.camera_id): v for v in db.scalars(select(Video).where(Video.trial_id == job.trial_id))}
    for camera_id, checksum in pinned["videos"].items():
        video = videos.get(camera_id)
        if video is None or video.checksum != checksum:
            raise Conflict(f"a video of trial {job.trial_id} changed or was removed after job {job.id} was created; "
                           "process the trial again", problem_type="inputs-changed", input="videos")
        camera = db.get_one(Camera, video.camera_id)
        files[VIDEO_PREFIX + camera.name] = InputFile(video.path, video.checksum, {"camera": camera.name})
    files.update(_pinned_model(db, job, DETECTOR_MODEL))
    return files


def detection_spec(plan: StagePlan, storage: Storage) -> DetectorSpec:
    """The detector of a detect plan: MediaPipe, or the pinned model on the GPU when there is one."""
    model = plan.files.get(DETECTOR_MODEL)
    if model is None:
        return DetectorSpec(MEDIAPIPE)
    import torch

    device = "cuda" if torch.cuda.is_available() else "cpu"
    return DetectorSpec("rcnn", checkpoint=storage.local_path(model.key), sha256=model.checksum, device=device,
                        batch_size=8 if device == "cuda" else 1)


def camera_video_name(camera: str) -> str:
    """How problems name a camera's stored video (never by its storage file name)."""
    return f"the video of camera {camera}"


def _detect(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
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
                                   progress=camera_progress, checksums=checksums)
    except AnatomocapError as exc:
        # The job's problem names the cameras, never the storage files their videos are kept in.
        raise renamed_error(exc, {path: camera_video_name(camera) for camera, path in videos.items()}) from None
    path = folder / "detections.npz"
    write_detections(detections, path)
    storage.remove_work_folder(plan.folder)
    return [OutputFile(DETECTIONS, path, "application/octet-stream",
                       {"detector": detections.metadata["detector"], "simulated": False,
                        "warnings": detections.metadata["warnings"]})]


def markers_json_text(markers: Trajectories, *, ray_count: np.ndarray | None = None,
                      max_ray_distance_m: np.ndarray | None = None) -> str:
    """The API's JSON form of markers (``anatomocap-markers`` version 1).

    Members: ``names`` (K,), ``frame_rate`` (Hz), ``time_s`` (F,), ``positions_mm`` (F, K, 3) with ``null``
    for a missing marker, ``metadata``; with diagnostics also ``ray_count`` (F, K) and
    ``max_ray_distance_mm`` (F, K, ``null`` where no estimate).
    """
    def rounded(values: np.ndarray) -> list:
        return [None if not np.isfinite(v) else round(float(v), 6) for v in values]

    points_mm = markers.points * 1e3
    present = np.isfinite(points_mm).all(axis=-1)
    positions = [[rounded(points_mm[f, k]) if present[f, k] else None for k in range(len(markers.names))]
                 for f in range(markers.n_frames)]
    document: dict[str, Any] = {
        "format": MARKERS_JSON_FORMAT,
        "version": 1,
        "units": {"position": "mm", "time": "s"},
        "names": list(markers.names),
        "frame_rate": markers.frame_rate,
        "time_s": [round(float(t), 9) for t in markers.time_s],
        "positions_mm": positions,
        "metadata": markers.metadata,
    }
    if ray_count is not None:
        document["ray_count"] = np.asarray(ray_count, dtype=int).tolist()
    if max_ray_distance_m is not None:
        document["max_ray_distance_mm"] = [rounded(row) for row in np.asarray(max_ray_distance_m) * 1e3]
    return json.dumps(document, separators=(",", ":"), allow_nan=False)


def _read_markers(storage: Storage, file: InputFile):
    """Markers stored by a stage as CSV, with their recorded metadata and frame rate."""
    csv = read_markers_csv(storage.local_path(file.key), frame_rate=file.meta["frame_rate"])
    t = csv.trajectories
    metadata = {key: file.meta[key] for key in ("simulated", "method", "source", "marker_sources")
                if key in file.meta}
    if FILLED_KEY in t.metadata:
        metadata[FILLED_KEY] = t.metadata[FILLED_KEY]
    return Trajectories(t.points, t.names, t.frame_rate, t.time_s, metadata), csv


def stage_markers_f32(storage: Storage, artifact: Artifact) -> bytes:
    """The f32 document (``anatomocap.io.markers_f32``) of a stage's stored markers or joint centres (CSV),
    for a job whose export wrote no f32 file (a job from before the format existed, or one asked for other
    formats)."""
    trajectories, csv = _read_markers(storage, InputFile(artifact.path, artifact.checksum, artifact.meta))
    return markers_f32_bytes(trajectories, ray_count=csv.ray_count, max_ray_distance_m=csv.max_ray_distance_m)


def _triangulate(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    detections = read_detections(storage.local_path(plan.files[DETECTIONS].key)).for_rig(plan.rig)
    config = StrategicConfig.from_dict(plan.config["triangulation"])
    temporal = TemporalConfig.from_dict(plan.config["temporal"]) if "temporal" in plan.config else None
    reconstruction = reconstruct(plan.rig, detections, plan.config["method"], config,
                                 lambda done, total: progress(done / max(total, 1)), temporal)
    result, names = reconstruction.result, reconstruction.camera_names
    offsets, coverages = recorded_timing_and_coverage(plan.rig, plan.calibration_quality or {})
    markers = exposure_timed(reconstruction.markers, offsets, names)
    path = folder / "markers.csv"
    write_markers(markers, path, ray_count=result.ray_count, max_ray_distance_m=result.max_ray_distance_m)
    meta = {"source": "triangulation", "method": plan.config["method"],
            "simulated": markers.metadata["simulated"], "detector": markers.metadata["detector"],
            "cameras": list(names), "markers": list(markers.names),
            "n_frames": markers.n_frames, "frame_rate": markers.frame_rate,
            "exposure_offset_s": markers.metadata.get("exposure_offset_s", 0.0)}
    if coverages:
        uncovered = uncovered_points(coverages, names, detections.keypoints, result.camera_mask)
        flagged = uncovered & np.isfinite(markers.points).all(axis=-1)
        meta["calibration_coverage"] = {
            **coverage_summary(uncovered, markers.points, markers.names),
            "uncovered_frames": {name: [list(r) for r in frame_ranges(np.flatnonzero(flagged[:, k]))]
                                 for k, name in enumerate(markers.names) if flagged[:, k].any()}}
    return [OutputFile(MARKERS, path, MEDIA_TYPES["csv"], meta)]


def _joint_centres(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    markers, _ = _read_markers(storage, plan.files[MARKERS])
    parameters = {k: v for k, v in plan.config["joint_centres"].items() if k != "preset"}
    config = JointCentreConfig(**parameters)
    if "marker_sources" in markers.metadata:
        centres, _ = augmented_joint_centres(markers, config)
    else:
        centres = joint_centres_from(markers, config)
    path = folder / "joint_centres.csv"
    write_markers(centres, path)
    progress(1.0)
    meta = {"source": "joint_centres", "simulated": bool(markers.metadata.get("simulated", False)),
            "markers": list(centres.names), "n_frames": centres.n_frames, "frame_rate": centres.frame_rate,
            "from": centres.metadata["joint_centres"].get("source", "anatomical-markers"),
            "note": centres.metadata["joint_centres"].get("note")}
    return [OutputFile(JOINT_CENTRES, path, MEDIA_TYPES["csv"], meta)]


def _report(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    estimate, csv = _read_markers(storage, plan.files[MARKERS])
    centre_parameters = {k: v for k, v in plan.config["joint_centres"].items() if k != "preset"}
    ground_truth = None
    if GROUND_TRUTH in plan.files:
        file = plan.files[GROUND_TRUTH]
        recording = read_ground_truth(storage.local_path(file.key), file.meta["marker_set"])
        ground_truth = align_ground_truth(estimate, recording, plan.config["report"]["time_offset_s"])
    progress(0.3)
    markers_meta = plan.files[MARKERS].meta
    method = {"name": plan.config["method"], "triangulation": plan.config["method"],
              "cameras": markers_meta.get("cameras"), "detector": markers_meta.get("detector")}
    report = trial_report(estimate, ground_truth, method=method, config=plan.config,
                          joint_centre_config=(JointCentreConfig(**centre_parameters)
                                               if ground_truth is not None else None),
                          ray_count=csv.ray_count, max_ray_distance_m=csv.max_ray_distance_m)
    summary = (augmentation.read_summary(storage.local_path(plan.files[augmentation.AUGMENTATION].key))
               if augmentation.AUGMENTATION in plan.files else None)
    report = replace(report, marker_set=augmentation.marker_set(estimate, plan.config["detector"], summary),
                     calibration_coverage=markers_meta.get("calibration_coverage"))
    path = folder / "report.json"
    write_report_json(report, path)
    progress(0.5)
    meta = {"simulated": report.simulated, "ground_truth": ground_truth is not None,
            "marker_set": report.marker_set}
    outputs = [OutputFile(REPORT, path, MEDIA_TYPES["json"], meta)]
    plots = write_report_plots(report, folder / "plots")
    outputs += [OutputFile(kind, plot, MEDIA_TYPES["png"], {"plot": True}) for kind, plot in plots.items()]
    progress(1.0)
    return outputs


def _export(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    formats, y_up = plan.config["export"]["formats"], plan.config["export"]["y_up"]
    outputs = []
    for kind in (MARKERS, JOINT_CENTRES):
        if kind not in plan.files:
            continue
        trajectories, csv = _read_markers(storage, plan.files[kind])
        meta = {"markers": list(trajectories.names), "n_frames": trajectories.n_frames,
                "simulated": bool(trajectories.metadata.get("simulated", False))}
        for fmt in formats:
            path = folder / f"{kind}.{fmt}"
            if fmt == "json":
                text = markers_json_text(trajectories, ray_count=csv.ray_count,
                                         max_ray_distance_m=csv.max_ray_distance_m)
                with atomic_path(path) as tmp:
                    tmp.write_text(text, encoding="utf-8")
            elif fmt == "f32":
                data = markers_f32_bytes(trajectories, ray_count=csv.ray_count,
                                         max_ray_distance_m=csv.max_ray_distance_m)
                with atomic_path(path) as tmp:
                    tmp.write_bytes(data)
            else:
                diagnostics = {"ray_count": csv.ray_count, "max_ray_distance_m": csv.max_ray_distance_m}
                write_markers(trajectories, path, y_up=y_up and fmt == "trc",
                              **(diagnostics if fmt == "csv" else {}))
            outputs.append(OutputFile(f"{kind}_{fmt}", path, MEDIA_TYPES[fmt],
                                      {**meta, "format": fmt, "y_up": y_up and fmt == "trc"}))
        progress(1.0 if kind == JOINT_CENTRES else 0.5)
    return outputs


def _augment(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    markers, csv = _read_markers(storage, plan.files[MARKERS])
    augmenter = None
    if AUGMENTER_MODEL in plan.files:
        from anatomocap.io.augmenter_checkpoint import load_lab_augmenter

        model = plan.files[AUGMENTER_MODEL]
        augmenter = load_lab_augmenter(storage.local_path(model.key), sha256=model.checksum)
    files = augmentation.augment_stage(markers, csv.ray_count, csv.max_ray_distance_m, plan.files[MARKERS].meta,
                                       plan.config, folder, augmenter=augmenter)
    progress(1.0)
    return [OutputFile(kind, path, MEDIA_TYPES["csv" if kind == MARKERS else "json"], meta)
            for kind, path, meta in files]


def _kinematics(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    from anatomocap.services.kinematics import compute_kinematics

    return compute_kinematics(plan, storage, progress, folder)


_COMPUTE = {"detect": _detect, "triangulate": _triangulate, "augment": _augment, "joint_centres": _joint_centres,
            "kinematics": _kinematics, "report": _report, "export": _export}


def compute_stage(plan: StagePlan, storage: Storage, progress: Progress, folder: Path) -> list[OutputFile]:
    """Run the stage's core step on its inputs; output files go into ``folder`` (a scratch folder).

    ``progress(fraction)`` is called with the stage's progress in [0, 1] (often, for triangulation).

    Raises:
        AnatomocapError: inputs the pipeline cannot use (the job fails with this problem).
        Conflict: ``missing-inputs`` (neither detections nor videos).
    """
    return _COMPUTE[plan.stage](plan, storage, progress, folder)


def record_outputs(db: Session, storage: Storage, plan: StagePlan, files: list[OutputFile]) -> dict[str, int]:
    """Move the stage's files into storage under the plan's key and add their artifacts, as the first writes
    of ``db``'s transaction (flushed; the caller commits them with the job's update). If another worker
    stored the same outputs meanwhile, the transaction is rolled back and those are returned instead.

    Returns:
        {kind: artifact id}.
    """
    if plan.done is not None:
        return dict(plan.done)
    stored = [(file, storage.put_file(f"{plan.folder}/{file.path.name}", file.path)) for file in files]
    artifacts = [Artifact(trial_id=plan.trial_id, job_id=plan.job_id, stage=plan.stage, kind=file.kind,
                          path=obj.key, checksum=obj.sha256, size_bytes=obj.size_bytes,
                          content_type=file.content_type, config_hash=plan.config_hash,
                          inputs_hash=plan.inputs_hash, meta=file.meta)
                 for file, obj in stored]
    db.add_all(artifacts)
    try:
        db.flush()
    except IntegrityError:
        db.rollback()
        existing = db.scalars(select(Artifact).where(
            Artifact.trial_id == plan.trial_id, Artifact.stage == plan.stage,
            Artifact.config_hash == plan.config_hash, Artifact.inputs_hash == plan.inputs_hash)).all()
        return {a.kind: a.id for a in existing}
    return {a.kind: a.id for a in artifacts}


def stage_weights(stages: Iterable[str], *, video_detection: bool = False) -> dict[str, float]:
    """Each stage's share of the job's progress, summing to 1 (detection from video weighs
    :data:`VIDEO_DETECT_WEIGHT`)."""
    weights = {s: VIDEO_DETECT_WEIGHT if s == "detect" and video_detection else STAGE_WEIGHTS[s] for s in stages}
    total = sum(weights.values())
    return {s: weight / total for s, weight in weights.items()}
