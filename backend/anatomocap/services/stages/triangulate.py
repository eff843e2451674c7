"""The ``triangulate`` stage: the trial's 2D detections → 3D virtual markers (``pipeline.triangulate.run``:
strategic, weighted or temporal, ALGORITHMS.md §3), time-stamped at the rig's mean exposure and flagged where
a ray left the calibration's covered image cells, as the calibration's report recorded them."""

from __future__ import annotations

from pathlib import Path

from anatomocap.core.triangulation import StrategicConfig, TemporalConfig
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.markers import write_markers
from anatomocap.pipeline import triangulate
from anatomocap.services.calibrations import recorded_timing_and_coverage
from anatomocap.services.stages import base
from anatomocap.services.stages.base import DETECTIONS, MARKERS, MEDIA_TYPES, config_keys
from anatomocap.services.storage import Storage


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    """The uploaded detections, else the detect stage's; and the calibration."""
    uploaded = inputs.upload(DETECTIONS, "detections")
    inputs.calibration()
    return {DETECTIONS: uploaded if uploaded is not None else inputs.earlier(DETECTIONS)}


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    detections = read_detections(storage.local_path(plan.files[DETECTIONS].key)).for_rig(plan.rig)
    offsets, coverages = recorded_timing_and_coverage(plan.rig, plan.calibration_quality or {})
    triangulated = triangulate.run(
        plan.rig, detections, method=plan.config["method"],
        config=StrategicConfig.from_dict(plan.config["triangulation"]),
        temporal=TemporalConfig.from_dict(plan.config["temporal"]) if "temporal" in plan.config else None,
        time_offsets_s=offsets, coverages=coverages, progress=lambda done, total: progress(done / max(total, 1)))
    markers, result = triangulated.markers, triangulated.reconstruction.result
    path = folder / "markers.csv"
    write_markers(markers, path, ray_count=result.ray_count, max_ray_distance_m=result.max_ray_distance_m)
    meta = {"source": "triangulation", "method": plan.config["method"],
            "simulated": markers.metadata["simulated"], "detector": markers.metadata["detector"],
            "cameras": list(triangulated.reconstruction.camera_names), "markers": list(markers.names),
            "n_frames": markers.n_frames, "frame_rate": markers.frame_rate,
            "exposure_offset_s": markers.metadata.get("exposure_offset_s", 0.0)}
    if triangulated.uncovered is not None:
        meta["calibration_coverage"] = {**triangulated.coverage_summary(),
                                        "uncovered_frames": triangulated.uncovered_frames()}
    return [base.OutputFile(MARKERS, path, MEDIA_TYPES["csv"], meta)]


STAGE = base.Stage("triangulate", requires=("detect",), weight=6.0,
              config=config_keys("method", "triangulation", "temporal"), inputs=_inputs, compute=_compute)
