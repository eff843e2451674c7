"""The ``report`` stage: the trial's quality figures (ray counts, maxRayDistance, gaps, calibration coverage)
and, with an uploaded ground truth, the error report of ALGORITHMS.md §5, with its plots."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from anatomocap.core.evaluation.report import trial_report
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.report_files import write_report_json, write_report_plots
from anatomocap.pipeline.evaluate import align_ground_truth
from anatomocap.pipeline.triangulate import method_description
from anatomocap.services.choices import detector_label
from anatomocap.services.stages import augment, base
from anatomocap.services.stages.base import (
    AUGMENTATION,
    GROUND_TRUTH,
    MARKERS,
    MEDIA_TYPES,
    REPORT,
    config_keys,
    read_markers,
)
from anatomocap.services.stages.joint_centres import centre_config
from anatomocap.services.storage import Storage

_KEYS = config_keys("method", "triangulation", "temporal", "joint_centres", "report")


def _config(job_config: dict[str, Any], inputs: base.StageInputs) -> dict[str, Any]:
    return {**_KEYS(job_config, inputs), "detector": detector_label(job_config)}


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    """The markers, the augment stage's summary when it ran, and the uploaded ground truth, if any."""
    files = {MARKERS: inputs.earlier(MARKERS)}
    if inputs.has_output(AUGMENTATION):
        files[AUGMENTATION] = inputs.earlier(AUGMENTATION)
    truth = inputs.upload(GROUND_TRUTH, "ground truth")
    if truth is not None:
        files[GROUND_TRUTH] = truth
    return files


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    estimate, csv = read_markers(storage, plan.files[MARKERS])
    ground_truth = None
    if GROUND_TRUTH in plan.files:
        file = plan.files[GROUND_TRUTH]
        recording = read_ground_truth(storage.local_path(file.key), file.meta["marker_set"])
        ground_truth = align_ground_truth(estimate, recording, plan.config["report"]["time_offset_s"])
    progress(0.3)
    markers_meta = plan.files[MARKERS].meta
    report = trial_report(estimate, ground_truth,
                          method=method_description(plan.config["method"], markers_meta.get("cameras"),
                                                    markers_meta.get("detector")),
                          config=plan.config,
                          joint_centre_config=centre_config(plan.config) if ground_truth is not None else None,
                          ray_count=csv.ray_count, max_ray_distance_m=csv.max_ray_distance_m)
    summary = (augment.read_summary(storage.local_path(plan.files[AUGMENTATION].key))
               if AUGMENTATION in plan.files else None)
    report = replace(report, marker_set=augment.marker_set(estimate, plan.config["detector"], summary),
                     calibration_coverage=markers_meta.get("calibration_coverage"))
    path = folder / "report.json"
    write_report_json(report, path)
    progress(0.5)
    meta = {"simulated": report.simulated, "ground_truth": ground_truth is not None,
            "marker_set": report.marker_set}
    outputs = [base.OutputFile(REPORT, path, MEDIA_TYPES["json"], meta)]
    plots = write_report_plots(report, folder / "plots")
    outputs += [base.OutputFile(kind, plot, MEDIA_TYPES["png"], {"plot": True}) for kind, plot in plots.items()]
    progress(1.0)
    return outputs


STAGE = base.Stage("report", requires=("triangulate",), weight=3.0, config=_config, inputs=_inputs, compute=_compute)
