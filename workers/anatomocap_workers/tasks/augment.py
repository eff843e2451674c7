"""Anatomical markers from wild keypoints (OpenCap's LSTM augmenter v0.3), after triangulation."""

from __future__ import annotations

from anatomocap.services.queue import task_name
from anatomocap_workers.app import app
from anatomocap_workers.runtime import run_stage


@app.task(name=task_name("augment"), bind=True)
def augment(self, job_id: int) -> None:
    run_stage(self, job_id, "augment")
