"""The triangulate stage: 2D detections and a calibration → 3D virtual markers (ALGORITHMS.md §3), with the
exposure timing and calibration coverage, in memory (:func:`run`, what the CLI and the workers both call) and
on files (:func:`triangulate_files`).

Every stage computes everything first and writes afterwards, each file atomically, so bad input raises a
typed error (``anatomocap.core.errors``) and leaves nothing half-written.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from anatomocap.core.calibration.coverage import (
    ImageCoverage,
    coverage_from_metadata,
    coverage_summary,
    uncovered_points,
)
from anatomocap.core.calibration.frames import frame_ranges
from anatomocap.core.camera import Rig
from anatomocap.core.detections import Detections
from anatomocap.core.evaluation.report import TrialReport, trial_report
from anatomocap.core.reconstruction import Reconstruction, reconstruct
from anatomocap.core.synchronisation import SyncResult, require_synchronous
from anatomocap.core.timing import rig_exposure_offset_s
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.triangulation import DEFAULT_METHOD, PRESETS, StrategicConfig, TemporalConfig
from anatomocap.io.calibration import read_calibration
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.markers import write_markers
from anatomocap.io.report_files import write_report_json
from anatomocap.io.sync_json import read_sync
from anatomocap.io.triangulation_npz import write_triangulation_diagnostics
from anatomocap.pipeline.synchronise import synchronised


@dataclass(frozen=True, eq=False)
class Triangulated:
    """A triangulated trial.

    Attributes:
        reconstruction: the markers (F, K, 3) metres, time-stamped at the rig's mean exposure time
            (:func:`exposure_timed`), with the triangulation's diagnostics.
        uncovered: (F, K) bool, a point triangulated from a ray through an image cell the calibration did not
            cover (``core.calibration.coverage``); None when the calibration records no coverage.
    """

    reconstruction: Reconstruction
    uncovered: np.ndarray | None

    @property
    def markers(self) -> Trajectories:
        return self.reconstruction.markers

    def coverage_summary(self) -> dict | None:
        """The report's ``calibration_coverage`` (``coverage_summary``), None without coverage."""
        if self.uncovered is None:
            return None
        return coverage_summary(self.uncovered, self.markers.points, self.markers.names)

    def uncovered_frames(self) -> dict[str, list[list[int]]]:
        """{marker: [[first, last] frame, …]} of the estimated points flagged uncovered (0-based, inclusive)."""
        if self.uncovered is None:
            return {}
        flagged = self.uncovered & np.isfinite(self.markers.points).all(axis=-1)
        return {name: [list(r) for r in frame_ranges(np.flatnonzero(flagged[:, k]))]
                for k, name in enumerate(self.markers.names) if flagged[:, k].any()}


def run(rig: Rig, detections: Detections, *, method: str = DEFAULT_METHOD, config: StrategicConfig | None = None,
        temporal: TemporalConfig | None = None, time_offsets_s: Mapping[str, float] | None = None,
        coverages: Mapping[str, ImageCoverage] | None = None, progress=None) -> Triangulated:
    """Triangulate every keypoint of a trial (``core.reconstruction.reconstruct``) and time and flag it.

    Args:
        rig: the calibration; detections: (C, F, K, 3), cameras named like the rig's.
        method, config, temporal: ``temporal`` (the default, ``DEFAULT_METHOD``), ``strategic`` (``paper``
            preset) or ``weighted``.
        time_offsets_s: the cameras' fitted exposure offsets {name: s}, from the calibration; they move the
            markers' time stamps to the rig's mean exposure time (``core.timing.rig_exposure_offset_s``).
        coverages: the cameras' covered image cells {name: coverage}, from the calibration.
        progress: ``progress(done_frames, total_frames)``.

    Raises:
        InvalidDetections, InvalidConfig, InvalidCalibration: see ``reconstruct``.
    """
    reconstruction = reconstruct(rig, detections, method, config, progress, temporal)
    reconstruction = replace(reconstruction, markers=exposure_timed(reconstruction.markers, time_offsets_s,
                                                                    reconstruction.camera_names))
    uncovered = None
    if coverages:
        uncovered = uncovered_points(coverages, reconstruction.camera_names, detections.for_rig(rig).keypoints,
                                     reconstruction.result.camera_mask)
    return Triangulated(reconstruction, uncovered)


def synchronised_run(rig: Rig, detections: Detections, sync: SyncResult, **options) -> Triangulated:
    """:func:`run` on detections of cameras that were not started together: each camera's tracks resampled to the
    reference camera's frames over the span all cameras cover (``pipeline.synchronise.synchronised``); the
    markers are time-stamped on the reference camera's clock (its frame 0 at 0 s) and their metadata's
    ``synchronisation`` holds the offsets and the span (frames kept, each camera's frames dropped).

    Raises:
        SynchronisationFailed: no frame every camera covers; and see :func:`run`.
    """
    resampled, span = synchronised(rig, detections, sync)
    triangulated = run(rig, resampled, **options)
    markers = triangulated.markers
    timed = Trajectories(markers.points, markers.names, markers.frame_rate, markers.time_s + span.start_s,
                         {**markers.metadata, "synchronisation": resampled.metadata["synchronisation"]})
    return replace(triangulated, reconstruction=replace(triangulated.reconstruction, markers=timed))


def exposure_timed(markers: Trajectories, time_offsets_s: Mapping[str, float] | None,
                   camera_names: tuple[str, ...]) -> Trajectories:
    """Triangulated markers with their time stamps at the rig's mean exposure time: the nominal time plus
    ``core.timing.rig_exposure_offset_s`` of the calibration's per-camera offsets, recorded as the metadata's
    ``exposure_offset_s`` (the markers unchanged without offsets)."""
    offset_s = rig_exposure_offset_s(time_offsets_s or {}, camera_names)
    if offset_s == 0.0:
        return markers
    return Trajectories(markers.points, markers.names, markers.frame_rate, markers.time_s + offset_s,
                        {**markers.metadata, "exposure_offset_s": offset_s})


def method_description(method: str, cameras, detector: str | None) -> dict:
    """The ``method`` of a trial report: the triangulation method, the cameras used (C,) and the detector."""
    return {"name": method, "triangulation": method, "cameras": None if cameras is None else list(cameras),
            "detector": detector}


def triangulate_files(calibration_path: str | os.PathLike, detections_path: str | os.PathLike,
                      output_path: str | os.PathLike, *, method: str = DEFAULT_METHOD,
                      config: StrategicConfig | None = None, report_path: str | os.PathLike | None = None,
                      diagnostics_path: str | os.PathLike | None = None, y_up: bool = False,
                      sync_path: str | os.PathLike | None = None, progress=None) -> tuple[Reconstruction, TrialReport]:
    """Triangulate a detections file with a calibration file (:func:`run`) and write the markers (TRC, C3D or
    CSV).

    Args:
        calibration_path: ``.toml`` (Pose2Sim/anipose) or ``.qca.txt``; its ``[metadata]`` ``time_offsets_s``
            and ``image_coverage`` are used when it has them (see :func:`run`).
        detections_path: detections ``.npz`` (DESIGN.md contract); every keypoint is triangulated.
        output_path: markers file, mm in the calibration's world frame (``y_up`` for OpenSim's axes, TRC only).
        report_path: optional JSON report of the triangulation quality (ray counts, maxRayDistance, gaps, and
            ``calibration_coverage``).
        diagnostics_path: optional ``.npz`` of per-point cameras used, ray counts, maxRayDistance and the
            ``uncovered`` flags (F, K).
        sync_path: SYNC.json (``anatomocap sync``): every camera's tracks are resampled to the reference
            camera's frames over the span all cameras cover (:func:`synchronised_run`). Without it, cameras of
            different lengths or rates are refused.

    Raises:
        InvalidCalibration, InvalidDetections, InvalidConfig, InvalidTrajectories: nothing is written then.
    """
    from anatomocap.io.calibration_report import calibration_metadata

    config = config or PRESETS["paper"]
    rig = read_calibration(calibration_path)
    metadata = calibration_metadata(calibration_path)
    coverages = {c.camera: c for c in coverage_from_metadata(rig, metadata)}
    detections = read_detections(detections_path)
    if sync_path is not None:
        triangulated = synchronised_run(rig, detections, read_sync(sync_path, detections.for_rig(rig).camera_names),
                                        method=method, config=config, time_offsets_s=metadata.get("time_offsets_s"),
                                        coverages=coverages, progress=progress)
    else:
        require_synchronous(detections)
        triangulated = run(rig, detections, method=method, config=config,
                           time_offsets_s=metadata.get("time_offsets_s"), coverages=coverages, progress=progress)
    reconstruction, result = triangulated.reconstruction, triangulated.reconstruction.result
    report = trial_report(reconstruction.markers, method=method_description(
                              method, reconstruction.camera_names, reconstruction.markers.metadata.get("detector")),
                          config=config.to_dict(), ray_count=result.ray_count,
                          max_ray_distance_m=result.max_ray_distance_m)
    if triangulated.uncovered is not None:
        report = replace(report, calibration_coverage=triangulated.coverage_summary())
    write_markers(reconstruction.markers, output_path, y_up=y_up, ray_count=result.ray_count,
                  max_ray_distance_m=result.max_ray_distance_m)
    if diagnostics_path is not None:
        write_triangulation_diagnostics(result, reconstruction.camera_names, reconstruction.markers.names,
                                        diagnostics_path, uncovered=triangulated.uncovered)
    if report_path is not None:
        write_report_json(report, report_path)
    return reconstruction, report
