"""The ``joint_centres`` stage: the 12 joint centres of the trial's markers (``pipeline.joint_centres.run``,
ALGORITHMS.md §4)."""

from __future__ import annotations

from pathlib import Path

from anatomocap.core.joint_centres import JointCentreConfig
from anatomocap.io.markers import write_markers
from anatomocap.pipeline import joint_centres
from anatomocap.services.stages import base
from anatomocap.services.stages.base import JOINT_CENTRES, MARKERS, MEDIA_TYPES, config_keys, read_markers
from anatomocap.services.storage import Storage


def centre_config(config: dict) -> JointCentreConfig:
    """The joint-centre rules of a stage's configuration (its ``joint_centres``, less the preset's name)."""
    return JointCentreConfig(**{k: v for k, v in config["joint_centres"].items() if k != "preset"})


def _inputs(inputs: base.StageInputs) -> dict[str, base.InputFile]:
    return {MARKERS: inputs.earlier(MARKERS)}


def _compute(plan: base.StagePlan, storage: Storage, progress: base.Progress, folder: Path) -> list[base.OutputFile]:
    markers, _ = read_markers(storage, plan.files[MARKERS])
    centres = joint_centres.run(markers, centre_config(plan.config))
    path = folder / "joint_centres.csv"
    write_markers(centres, path)
    progress(1.0)
    meta = {"source": "joint_centres", "simulated": bool(markers.metadata.get("simulated", False)),
            "markers": list(centres.names), "n_frames": centres.n_frames, "frame_rate": centres.frame_rate,
            "from": centres.metadata["joint_centres"].get("source", "anatomical-markers"),
            "note": centres.metadata["joint_centres"].get("note")}
    return [base.OutputFile(JOINT_CENTRES, path, MEDIA_TYPES["csv"], meta)]


STAGE = base.Stage("joint_centres", requires=("triangulate",), weight=1.0, config=config_keys("joint_centres"),
              inputs=_inputs, compute=_compute)
