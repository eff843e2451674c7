"""Training jobs: a lab manager chooses marker-based sessions of a rig; a job on the ``gpu`` queue builds the
training set, trains the 67-keypoint Keypoint R-CNN and registers it as a detector model (``GET /jobs/{id}``
follows it; once succeeded, ``outputs.detector_model`` is the model's id)."""

from __future__ import annotations

from fastapi import APIRouter, Request, status

from anatomocap.api.deps import Db, ManagerActor, NewLocation
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.datasets import TrainingJobIn
from anatomocap.api.schemas.jobs import JobOut
from anatomocap.db.base import utcnow
from anatomocap.services import datasets

router = APIRouter(prefix="/training-jobs", tags=["training"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.post("", status_code=status.HTTP_202_ACCEPTED)
def start_training_job(body: TrainingJobIn, actor: ManagerActor, request: Request, location: NewLocation,
                       db: Db) -> JobOut:
    """Queue a training job. Sessions without a marker-based trial on the rig, an unknown preset, a taken model
    name: a problem, and no job."""
    values = body.model_dump()
    rig_id = values.pop("rig_id")
    job, dispatch = datasets.create_training_job(db, actor, rig_id, datasets.TrainingRequest(**values), utcnow())
    request.app.state.dispatcher.send(dispatch)
    location.set("get_job", job_id=job.id)
    return JobOut.of(job)
