"""The sync stage on files: cameras that were not started together → their time offsets (SYNC.json), and
detections resampled onto the reference camera's frames for triangulation (docs/synchronisation.md)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from anatomocap.core.camera import Rig
from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.synchronisation import (
    SyncConfig,
    SyncResult,
    SyncSpan,
    camera_tracks,
    resample_to_reference,
    synchronise,
)
from anatomocap.io.calibration import read_calibration
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.sync_json import write_sync


def synchronise_detections(rig: Rig, detections: Detections, config: SyncConfig | None = None, *,
                           reference: str | None = None) -> SyncResult:
    """The cameras' offsets from a trial's detections (``core.synchronisation.synchronise``).

    Raises:
        SynchronisationFailed, InvalidDetections, InvalidConfig: see ``synchronise`` and ``camera_tracks``.
    """
    return synchronise(camera_tracks(rig, detections), config, reference=reference)


def synchronised(rig: Rig, detections: Detections, sync: SyncResult) -> tuple[Detections, SyncSpan]:
    """The detections on the reference camera's frames over the span every camera covers
    (``core.synchronisation.resample_to_reference``)."""
    tracks = camera_tracks(rig, detections)
    return resample_to_reference(tracks, sync, detections.keypoint_names, detections.metadata)


def synchronise_files(calibration_path: str | os.PathLike, inputs: Sequence[str | os.PathLike],
                      output_path: str | os.PathLike, *, config: SyncConfig | None = None,
                      reference: str | None = None, detector=None, detections_path: str | os.PathLike | None = None,
                      workers: int = 1, progress=None) -> SyncResult:
    """``anatomocap sync``: one detections ``.npz``, or one video per camera (detected first, lengths and rates
    free), → SYNC.json.

    Args:
        detector: the ``DetectorSpec`` for videos; detections_path: where to keep their detections (default:
            discarded).

    Raises:
        SynchronisationFailed, InvalidDetections, InvalidVideo, DetectionFailed, InvalidConfig: nothing is
            written then.
    """
    from anatomocap.pipeline.detect import detect_files

    rig = read_calibration(calibration_path)
    inputs = [Path(p) for p in inputs]
    if len(inputs) == 1 and inputs[0].name.endswith(".npz"):
        detections = read_detections(inputs[0])
    elif inputs and not any(p.name.endswith(".npz") for p in inputs):
        if detector is None:
            raise InvalidConfig("videos need a detector", field="detector")
        if detections_path is not None:
            detections = detect_files(calibration_path, inputs, detector, detections_path, workers=workers,
                                      progress=progress, synchronised=False)
        else:
            with tempfile.TemporaryDirectory() as folder:
                detections = detect_files(calibration_path, inputs, detector, Path(folder) / "detections.npz",
                                          workers=workers, progress=progress, synchronised=False)
    else:
        raise InvalidConfig("give one detections .npz or one video per camera, not both", field="inputs",
                            inputs=[str(p) for p in inputs])
    result = synchronise_detections(rig, detections, config, reference=reference)
    write_sync(result, output_path)
    return result
