"""A calibration's image coverage, where it can be had: the cells of each camera's image that held the
calibration's own points (as its report recorded them), or else, for an imported file whose points are
unknown, the cells a trial's 2D detections made with it fell in (where its lens model is used, if not
where it was measured); with a plain sentence saying which, or why there is none."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.core.calibration.coverage import ImageCoverage, rig_coverage
from anatomocap.core.calibration.quality import board_report
from anatomocap.db.models import Artifact, Calibration, Trial
from anatomocap.io.calibration_report import CALIBRATION_POINTS_TITLE, plot_image_coverage
from anatomocap.io.detections_npz import read_detections
from anatomocap.services.calibrations import core_rig, get_calibration, image_coverage
from anatomocap.services.common import Actor
from anatomocap.services.errors import NotFound
from anatomocap.services.stages.base import DETECTIONS
from anatomocap.services.storage import Storage

#: Detections at or above this confidence count as points of the image in use (MediaPipe's and the
#: anatomical detector's confident keypoints; the weaker ones are often guesses at occluded joints).
MIN_CONFIDENCE = 0.5

RECORDED = "calibration"
FROM_DETECTIONS = "detections"
UNKNOWN = "none"


@dataclass(frozen=True)
class CalibrationCoverage:
    """``cameras``: each camera's covered cells (empty when unknown); ``source``: ``calibration`` (its own
    points), ``detections`` (trial ``trial_id``'s) or ``none``; ``note``: the sentence the page shows."""

    cameras: tuple[ImageCoverage, ...]
    source: str
    trial_id: int | None
    note: str


def _latest_detections(db: Session, calibration: Calibration) -> Artifact | None:
    """The newest detections (detected or uploaded) of a trial recorded with the calibration."""
    return db.scalar(select(Artifact).join(Trial, Trial.id == Artifact.trial_id)
                     .where(Trial.calibration_id == calibration.id, Artifact.kind == DETECTIONS)
                     .order_by(Artifact.id.desc()).limit(1))


def calibration_coverage(db: Session, storage: Storage, calibration: Calibration) -> CalibrationCoverage:
    """The calibration's image coverage: recorded by its report, else from the newest detections of a trial
    recorded with it (keypoints of confidence >= ``MIN_CONFIDENCE``, ``core.calibration.coverage``'s 16-cell
    grid, 3 points a cell), else none, said plainly.

    Raises:
        InvalidDetections: the trial's stored detections cannot be read (a storage fault).
    """
    recorded = image_coverage(calibration)
    if recorded:
        return CalibrationCoverage(recorded, RECORDED, None,
                                   "The image cells that held the calibration's own points: where its lens "
                                   "model was measured.")
    artifact = _latest_detections(db, calibration)
    if artifact is None:
        return CalibrationCoverage((), UNKNOWN, None,
                                   "This calibration was imported from a file, which does not hold the points "
                                   "it was computed from, so where its lens model was measured is unknown. "
                                   "Once a trial recorded with it has detections, the image cells they cover "
                                   "are shown here.")
    rig = core_rig(calibration)
    detections = read_detections(storage.local_path(artifact.path)).for_rig(rig)
    keypoints = detections.keypoints  # (C, F, K, 3): x_px, y_px, confidence
    points = []
    for camera in rig:
        if camera.name not in detections.camera_names:
            points.append(np.empty((0, 2)))
            continue
        values = keypoints[detections.camera_names.index(camera.name)].reshape(-1, 3)
        points.append(values[values[:, 2] >= MIN_CONFIDENCE, :2])
    return CalibrationCoverage(rig_coverage(rig, points), FROM_DETECTIONS, artifact.trial_id,
                               f"Imported from a file, so its own points are unknown: shown instead are the "
                               f"image cells where trial {artifact.trial_id}'s detections (confidence ≥ "
                               f"{MIN_CONFIDENCE:g}) fell, which is where the lens model is used, not where "
                               f"it was measured.")


def coverage_png(db: Session, storage: Storage, actor: Actor, calibration_id: int) -> bytes:
    """Each camera's covered image cells as PNG (``io.calibration_report.plot_image_coverage``).

    Raises:
        NotFound: another lab's calibration, or one whose coverage is unknown (``calibration_coverage``).
    """
    calibration = get_calibration(db, actor, calibration_id)
    coverage = calibration_coverage(db, storage, calibration)
    if not coverage.cameras:
        raise NotFound("image coverage of calibration", calibration.id)
    title = (CALIBRATION_POINTS_TITLE if coverage.source == RECORDED else
             f"Image cells where trial {coverage.trial_id}'s detections fell (green): where the lens model is used")
    return plot_image_coverage(board_report(core_rig(calibration), {}, {}, None, image=coverage.cameras),
                               title=title)
