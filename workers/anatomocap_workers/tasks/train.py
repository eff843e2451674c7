"""A training job (``services.datasets``): the training set from the chosen marker-based sessions, the Keypoint
R-CNN trained on it (on the GPU when the worker has one), the checkpoint registered as a detector model. Sent to
the ``gpu`` queue."""

from __future__ import annotations

from anatomocap.services.datasets import STAGE
from anatomocap.services.queue import task_name
from anatomocap_workers.app import app
from anatomocap_workers.runtime import run_stage


@app.task(name=task_name(STAGE), bind=True)
def train(self, job_id: int) -> None:
    run_stage(self, job_id, STAGE)
