"""One Celery task per stage of the registry (``services.stages.registry.TASK_STAGES``: a trial's stages, a
rig's calibration, a training job), each named ``anatomocap.<stage>`` and taking ``[job_id]``; every task runs
its stage of the job through ``runtime.run_stage``."""

from __future__ import annotations

from celery import Task

from anatomocap.services.queue import task_name
from anatomocap.services.stages.registry import TASK_STAGES
from anatomocap_workers.app import app
from anatomocap_workers.runtime import run_stage


def _stage_task(stage: str) -> Task:
    def run(self: Task, job_id: int) -> None:
        run_stage(self, job_id, stage)

    run.__name__ = run.__qualname__ = stage
    run.__doc__ = f"Run the {stage} stage of job ``job_id``."
    return app.task(name=task_name(stage), bind=True)(run)


TASKS = {stage: _stage_task(stage) for stage in TASK_STAGES}
