"""Joint kinematics: OpenSim scaling and IK of the virtual markers, with the gait report."""

from __future__ import annotations

from anatomocap.services.queue import task_name
from anatomocap_workers.app import app
from anatomocap_workers.runtime import run_stage


@app.task(name=task_name("kinematics"), bind=True)
def kinematics(self, job_id: int) -> None:
    run_stage(self, job_id, "kinematics")
