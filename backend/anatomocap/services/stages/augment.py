"""The ``augment`` stage: anatomical markers from wild keypoints (``pipeline.augment``), and the ``marker_set``
of a trial's report and results.

The stage runs after ``triangulate``. With ``augment`` ``"auto"`` (the default) it augments when the
triangulated markers are wild keypoints (MediaPipe's, OpenPose's) and the subject record has both height and
mass; when they are missing it leaves the wild keypoints and the report says why. With ``"yes"`` the
process request is refused (``invalid-subject``) while height or mass is missing, and the stage augments
whatever keypoints it gets. ``"no"`` never augments. Its outputs: the markers (detected and augmented,
kind ``markers``, replacing the triangulated ones for the later stages) and always an ``augmentation`` JSON
saying whether it applied, by which model, and the hip-centre comparison.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from anatomocap.core.augmentation import Augmenter
from anatomocap.core.errors import InvalidSubject
from anatomocap.core.extras import require_torch
from anatomocap.core.trajectories import Trajectories
from anatomocap.db.models import Trial
from anatomocap.io._files import atomic_path
from anatomocap.io.markers import write_markers
from anatomocap.pipeline.augment import augment_trajectories, is_wild
from anatomocap.services.choices import augmenter_label
from anatomocap.services.stages import base
from anatomocap.services.stages.base import AUGMENTATION, AUGMENTER_MODEL, MARKERS, MEDIA_TYPES, read_markers
from anatomocap.services.storage import Storage


def subject_measurements(db: Session, trial_id: int) -> dict[str, Any]:
    """The trial's subject's ``code``, ``height_m`` and ``mass_kg`` (None where not recorded)."""
    subject = db.get_one(Trial, trial_id).session.subject
    return {"code": subject.code, "height_m": subject.height_m, "mass_kg": subject.mass_kg}


def require_measurements(db: Session, trial_id: int, mode: str) -> None:
    """Refuse a process request that asks for augmentation while the subject lacks height or mass.

    Raises:
        InvalidSubject: ``mode`` is ``"yes"`` and the subject record misses height or mass.
    """
    if mode != "yes":
        return
    subject = subject_measurements(db, trial_id)
    missing = [name for name in ("height_m", "mass_kg") if subject[name] is None]
    if missing:
        raise InvalidSubject.missing_measurements(missing, "The anatomical markers", missing=missing,
                                                  subject=subject["code"])


def _skip_reason(markers: Trajectories, mode: str, subject: dict[str, Any]) -> str | None:
    """Why the stage leaves the markers as they are, or None when it augments."""
    if mode == "no":
        return "Augmentation was turned off for this job (augment: no); the markers are the detector's keypoints."
    if mode == "auto" and not is_wild(markers):
        return "The detector gives anatomical landmarks directly; no augmentation."
    missing = [name for name in ("height_m", "mass_kg") if subject[name] is None]
    if missing:
        return (f"Anatomical markers need the subject's {' and '.join(missing)} (OpenCap's augmenter scales by "
                f"height and takes height and mass as inputs); record them on subject {subject['code']} and "
                "process again.")
    return None


def augment_stage(markers: Trajectories, ray_count: np.ndarray | None, max_ray_distance_m: np.ndarray | None,
                  meta: dict[str, Any], config: dict[str, Any], folder: Path,
                  augmenter: Augmenter | None = None) -> list[tuple[str, Path, dict]]:
    """Compute the augment stage on the triangulated markers.

    Args:
        markers: triangulated markers (metres) with their diagnostics (F, K) or None.
        meta: the triangulated markers' artifact metadata (copied to the augmented markers').
        config: the stage's configuration: ``augment`` (the mode) and ``subject`` (code, height_m, mass_kg).
        folder: scratch folder for the output files.
        augmenter: the job's lab augmenter model (``augmenter: model:ID`` or the lab's default); None: OpenCap's.

    Returns:
        [(kind, path, meta)]: the ``augmentation`` JSON, and the augmented ``markers`` CSV when it applied.

    Raises:
        InvalidSubject, UnknownMarkers, InvalidTrajectories, InvalidAugmenterModel: the job fails with it.
    """
    mode, subject = config["augment"], config["subject"]
    reason = _skip_reason(markers, mode, subject)
    summary: dict[str, Any] = {"applied": reason is None, "mode": mode, "reason": reason}
    outputs = []
    if reason is None:
        result = augment_trajectories(markers, subject["height_m"], subject["mass_kg"], augmenter=augmenter)
        augmented = result.augmented
        extra = len(augmented.augmented_names)
        rays = None if ray_count is None else np.concatenate([ray_count, np.zeros((markers.n_frames, extra), int)], 1)
        distance = None if max_ray_distance_m is None else np.concatenate(
            [max_ray_distance_m, np.full((markers.n_frames, extra), np.nan)], 1)
        path = folder / "markers.csv"
        write_markers(augmented.markers, path, ray_count=rays, max_ray_distance_m=distance)
        sources = augmented.markers.metadata["marker_sources"]
        summary.update(augmenter=sources["augmenter"], approximate=list(augmented.approximate),
                       hip_centres=result.hip_comparison, details=augmented.details)
        outputs.append((MARKERS, path, {**meta, "source": "augmentation", "markers": list(augmented.markers.names),
                                          "marker_sources": sources}))
    path = folder / "augmentation.json"
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(summary, allow_nan=False, default=float), encoding="utf-8")
    return [(AUGMENTATION, path, {"applied": reason is None}), *outputs]


def read_summary(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def _augmenter_kind(name: str) -> str:
    return "OpenCap's LSTM marker augmenter" if name.startswith("opencap") else "the lab's own augmenter model"


def marker_set(markers: Trajectories, detector: str, summary: dict[str, Any] | None) -> dict[str, Any]:
    """The report's and results' ``marker_set`` object.

    Returns:
        ``{"kind": "anatomical" | "augmented" | "wild", "detector": "mediapipe" | "model:ID" | "uploaded",
        "augmenter": {"name", "sha256"} | None, "reason": one sentence, "sources": {marker: "detected" |
        "augmented"}}``.
    """
    sources = markers.metadata.get("marker_sources")
    if sources is not None:
        return {"kind": "augmented", "detector": detector, "augmenter": sources["augmenter"],
                "reason": ("Anatomical markers were augmented from the detector's wild keypoints by "
                           f"{sources['augmenter']['name']} ({_augmenter_kind(sources['augmenter']['name'])}) with the "
                           "subject's "
                           "height and mass; the detected keypoints are kept beside them."),
                "sources": dict(sources["sources"])}
    detected = {name: "detected" for name in markers.names}
    if not is_wild(markers):
        origin = ("triangulated from the uploaded 2D detections" if detector == "uploaded"
                  else f"detected directly by {detector}")
        return {"kind": "anatomical", "detector": detector, "augmenter": None,
                "reason": f"Anatomical landmarks {origin}; no augmentation.", "sources": detected}
    reason = (summary or {}).get("reason") or ("The markers are the detector's wild keypoints; anatomical markers "
                                               "need augmentation, which this job did not run.")
    return {"kind": "wild", "detector": detector, "augmenter": None, "reason": reason, "sources": detected}


def _config(job_config: dict[str, Any], inputs: base.StageInputs) -> dict[str, Any]:
    return {"augment": job_config.get("augment", "auto"), "augmenter": augmenter_label(job_config),
            "subject": subject_measurements(inputs.db, inputs.job.trial_id)}


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    """The triangulated markers and the pinned lab augmenter model, if any."""
    return {MARKERS: inputs.earlier(MARKERS), **inputs.model(AUGMENTER_MODEL)}


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    markers, csv = read_markers(storage, plan.files[MARKERS])
    augmenter = None
    if AUGMENTER_MODEL in plan.files:
        require_torch("the lab's own augmenter")
        from anatomocap.io.augmenter_checkpoint import load_lab_augmenter

        model = plan.files[AUGMENTER_MODEL]
        augmenter = load_lab_augmenter(storage.local_path(model.key), sha256=model.checksum)
    files = augment_stage(markers, csv.ray_count, csv.max_ray_distance_m, plan.files[MARKERS].meta, plan.config,
                          folder, augmenter=augmenter)
    progress(1.0)
    return [base.OutputFile(kind, path, MEDIA_TYPES["csv" if kind == MARKERS else "json"], meta)
            for kind, path, meta in files]


STAGE = base.Stage("augment", requires=("triangulate",), weight=1.0, config=_config, inputs=_inputs, compute=_compute)
