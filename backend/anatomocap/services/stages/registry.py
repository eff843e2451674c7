"""The registry of a processing job's stages: the one source of their names, order, dependencies and progress
weights. The API's stage enum (``api/schemas/jobs.py``), the workers' tasks (``anatomocap_workers.tasks``)
and ``anatomocap process``'s order come from it."""

from __future__ import annotations

from collections.abc import Iterable

from anatomocap.core.errors import InvalidConfig
from anatomocap.services.stages import augment, detect, export, joint_centres, kinematics, report, triangulate
from anatomocap.services.stages.base import Stage

#: The stages of a trial's processing, in pipeline order (DESIGN.md "One trial through the pipeline").
REGISTRY: dict[str, Stage] = {stage.name: stage for stage in (
    detect.STAGE, triangulate.STAGE, augment.STAGE, joint_centres.STAGE, kinematics.STAGE, report.STAGE,
    export.STAGE)}
STAGES = tuple(REGISTRY)
#: The stages of a request that names none: kinematics needs the subject's height and mass, so it is asked for.
DEFAULT_STAGES = tuple(s for s in STAGES if s != kinematics.STAGE.name)
#: The single stage of a rig's calibration job (``services.calibration_jobs``) and of a training job
#: (``services.datasets``); each is a Celery task beside the trial's stages.
CALIBRATE = "calibrate"
TRAIN = "train"
TASK_STAGES = (*STAGES, CALIBRATE, TRAIN)


def expand_stages(requested: Iterable[str]) -> tuple[str, ...]:
    """The requested stages with the stages they need, in pipeline order.

    Raises:
        InvalidConfig: an unknown stage, or none.
    """
    wanted: set[str] = set()
    pending = list(requested)
    unknown = sorted({s for s in pending if s not in REGISTRY})
    if unknown:
        raise InvalidConfig(f"unknown stages {unknown}; known: {list(STAGES)}", field="stages",
                            unknown=unknown)
    if not pending:
        raise InvalidConfig("a job needs at least one stage", field="stages")
    while pending:
        stage = pending.pop()
        if stage not in wanted:
            wanted.add(stage)
            pending.extend(REGISTRY[stage].requires)
    return tuple(s for s in STAGES if s in wanted)


def stage_weights(stages: Iterable[str], *, video_detection: bool = False) -> dict[str, float]:
    """Each stage's share of the job's progress, summing to 1 (detection from video weighs
    ``detect.VIDEO_WEIGHT``; a calibration or training job's single stage weighs 1)."""
    weights = {s: detect.VIDEO_WEIGHT if s == detect.STAGE.name and video_detection
               else 1.0 if s in (CALIBRATE, TRAIN) else REGISTRY[s].weight for s in stages}
    total = sum(weights.values())
    return {s: weight / total for s, weight in weights.items()}
