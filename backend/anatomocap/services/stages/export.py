"""The ``export`` stage: the trial's markers and joint centres in the job's formats (JSON, f32, TRC, C3D,
CSV)."""

from __future__ import annotations

from pathlib import Path

from anatomocap.db.models import Artifact
from anatomocap.io._files import atomic_path
from anatomocap.io.markers import write_markers
from anatomocap.io.markers_f32 import markers_f32_bytes
from anatomocap.io.markers_json import markers_json_text
from anatomocap.services.stages import base
from anatomocap.services.stages.base import JOINT_CENTRES, MARKERS, MEDIA_TYPES, config_keys, read_markers
from anatomocap.services.storage import Storage


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    """The markers, and the joint centres when the job computed them."""
    files = {MARKERS: inputs.earlier(MARKERS)}
    if inputs.has_output(JOINT_CENTRES):
        files[JOINT_CENTRES] = inputs.earlier(JOINT_CENTRES)
    return files


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    formats, y_up = plan.config["export"]["formats"], plan.config["export"]["y_up"]
    outputs = []
    for kind in (MARKERS, JOINT_CENTRES):
        if kind not in plan.files:
            continue
        trajectories, csv = read_markers(storage, plan.files[kind])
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
            outputs.append(base.OutputFile(f"{kind}_{fmt}", path, MEDIA_TYPES[fmt],
                                      {**meta, "format": fmt, "y_up": y_up and fmt == "trc"}))
        progress(1.0 if kind == JOINT_CENTRES else 0.5)
    return outputs


def stage_markers_f32(storage: Storage, artifact: Artifact) -> bytes:
    """The f32 document (``anatomocap.io.markers_f32``) of a stage's stored markers or joint centres (CSV),
    for a job whose export wrote no f32 file (a job from before the format existed, or one asked for other
    formats)."""
    trajectories, csv = read_markers(storage, base.InputFile(artifact.path, artifact.checksum, artifact.meta))
    return markers_f32_bytes(trajectories, ray_count=csv.ray_count, max_ray_distance_m=csv.max_ray_distance_m)


STAGE = base.Stage("export", requires=("triangulate",), weight=1.0, config=config_keys("export"), inputs=_inputs,
              compute=_compute)
