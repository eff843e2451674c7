"""A trial's results: the outputs of its latest succeeded job (markers, joint centres, report, plots)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.db.enums import JobStatus
from anatomocap.db.models import Artifact, Job, Trial
from anatomocap.services.common import Actor
from anatomocap.services.errors import NotFound, ServiceError
from anatomocap.services.processing import REPORT, stage_markers_f32
from anatomocap.services.storage import Storage
from anatomocap.services.trials import get_trial


class ResultNotAvailable(NotFound):
    """The trial has no such result (not processed, results invalidated, or not produced by its job)."""

    type = "not-processed"
    title = "Result not available"

    def __init__(self, detail: str, *, problem_type: str | None = None, **fields) -> None:
        ServiceError.__init__(self, detail, problem_type=problem_type, **fields)


@dataclass(frozen=True)
class TrialResults:
    """The latest succeeded job of a trial and its outputs that still exist ({kind: artifact})."""

    trial: Trial
    job: Job
    artifacts: dict[str, Artifact]


def latest_results(db: Session, actor: Actor, trial_id: int) -> TrialResults:
    """The results of the trial's latest succeeded job.

    Raises:
        NotFound: unknown or another lab's trial.
        ResultNotAvailable: no job of the trial has succeeded (``not-processed``), or its results were
            invalidated since (an input was replaced: ``results-invalidated``).
    """
    trial = get_trial(db, actor, trial_id)
    job = db.scalar(select(Job).where(Job.trial_id == trial.id, Job.status == JobStatus.succeeded)
                    .order_by(Job.finished_at.desc(), Job.id.desc()).limit(1))
    if job is None:
        raise ResultNotAvailable(f"trial {trial.id} has not been processed yet: POST "
                                 f"/api/v1/trials/{trial.id}/process and wait for the job", trial_id=trial.id)
    ids = list((job.outputs or {}).values())
    artifacts = {a.kind: a for a in db.scalars(select(Artifact).where(Artifact.id.in_(ids)))}
    if len(artifacts) < len(set(ids)):
        raise ResultNotAvailable(f"the results of job {job.id} were invalidated when an input of trial "
                                 f"{trial.id} was replaced; process the trial again",
                                 problem_type="results-invalidated", trial_id=trial.id, job_id=job.id)
    return TrialResults(trial, job, artifacts)


def result_artifact(db: Session, actor: Actor, trial_id: int, kind: str, description: str) -> TrialResults:
    """The results, checked to include the output ``kind`` (``description`` names it in the message).

    Raises:
        ResultNotAvailable: as :func:`latest_results`, or the job did not produce ``kind``
            (``result-not-produced``: a stage or format it was not asked for).
    """
    results = latest_results(db, actor, trial_id)
    if kind not in results.artifacts:
        stages = ", ".join(results.job.stages)
        raise ResultNotAvailable(f"job {results.job.id} of trial {trial_id} (stages {stages}; export formats "
                                 f"{results.job.config['export']['formats']}) did not produce {description}",
                                 problem_type="result-not-produced", trial_id=trial_id, job_id=results.job.id,
                                 kind=kind)
    return results


def plot_names(results: TrialResults) -> list[str]:
    """The report's plots, by name."""
    return sorted(kind for kind, artifact in results.artifacts.items()
                  if artifact.stage == REPORT and artifact.meta.get("plot"))


def f32_document(db: Session, storage: Storage, actor: Actor, trial_id: int, kind: str,
                 description: str) -> tuple[TrialResults, Path | bytes]:
    """The f32 document of ``kind`` (``markers`` or ``joint_centres``) the review reads: the export's file, or,
    where the job's export wrote none (jobs from before the format, or asked for other formats), the
    document made from the stage's stored CSV.

    Raises:
        ResultNotAvailable: as :func:`result_artifact` for the stage's output ``kind``.
    """
    results = latest_results(db, actor, trial_id)
    exported = results.artifacts.get(f"{kind}_f32")
    if exported is not None:
        return results, storage.local_path(exported.path)
    results = result_artifact(db, actor, trial_id, kind, description)
    return results, stage_markers_f32(storage, results.artifacts[kind])
