"""A trial's results (markers, joint centres, report, plots, kinematics): each from the latest succeeded job
that produced it, so a later job that ran other stages (a kinematics-only job, an export in one format)
does not hide what an earlier job made; ``/results`` lists the outputs of the latest succeeded job."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.db.enums import JobStatus
from anatomocap.db.models import Artifact, Job, Trial
from anatomocap.services.common import Actor
from anatomocap.services.errors import NotFound, ServiceError
from anatomocap.services.jobs import JOB_FIELDS_ONLY
from anatomocap.services.stages.base import JOINT_CENTRES, MARKERS, REPORT
from anatomocap.services.stages.export import stage_markers_f32
from anatomocap.services.stages.kinematics import SUMMARY
from anatomocap.services.storage import Storage
from anatomocap.services.trials import get_trial


class ResultNotAvailable(NotFound, type="not-processed", title="Result not available"):
    """The trial has no such result (not processed, results invalidated, or not produced by its job)."""

    def __init__(self, detail: str, *, problem_type: str | None = None, **fields) -> None:
        ServiceError.__init__(self, detail, problem_type=problem_type, **fields)


@dataclass(frozen=True)
class TrialResults:
    """The latest succeeded job of a trial and its outputs that still exist ({kind: artifact})."""

    trial: Trial
    job: Job
    artifacts: dict[str, Artifact]


def _succeeded_jobs(db: Session, trial: Trial):
    """The trial's succeeded jobs, newest first (their own fields: ``JOB_FIELDS_ONLY``)."""
    return db.scalars(select(Job).where(Job.trial_id == trial.id, Job.status == JobStatus.succeeded)
                      .options(*JOB_FIELDS_ONLY).order_by(Job.finished_at.desc(), Job.id.desc()))


def _not_processed(trial: Trial) -> ResultNotAvailable:
    return ResultNotAvailable(f"trial {trial.id} has not been processed yet: process it on its page and wait "
                              "until the processing has finished", trial_id=trial.id)


def _results_of(db: Session, trial: Trial, job: Job) -> TrialResults:
    """The job's outputs; ResultNotAvailable (``results-invalidated``) where an input replaced since removed
    them."""
    ids = list((job.outputs or {}).values())
    artifacts = {a.kind: a for a in db.scalars(select(Artifact).where(Artifact.id.in_(ids)))}
    if len(artifacts) < len(set(ids)):
        raise ResultNotAvailable(f"the results of job {job.id} were invalidated when an input of trial "
                                 f"{trial.id} was replaced; process the trial again",
                                 problem_type="results-invalidated", trial_id=trial.id, job_id=job.id)
    return TrialResults(trial, job, artifacts)


def latest_results(db: Session, actor: Actor, trial_id: int) -> TrialResults:
    """The results of the trial's latest succeeded job.

    Raises:
        NotFound: unknown or another lab's trial.
        ResultNotAvailable: no job of the trial has succeeded (``not-processed``), or its results were
            invalidated since (an input was replaced: ``results-invalidated``).
    """
    trial = get_trial(db, actor, trial_id, with_calibration=False)
    job = _succeeded_jobs(db, trial).first()
    if job is None:
        raise _not_processed(trial)
    return _results_of(db, trial, job)


def result_artifact(db: Session, actor: Actor, trial_id: int, kind: str, description: str) -> TrialResults:
    """The results of the latest succeeded job that produced the output ``kind`` (``description`` names it
    in the message).

    Raises:
        NotFound: unknown or another lab's trial.
        ResultNotAvailable: no job of the trial has succeeded (``not-processed``); that job's results were
            invalidated (``results-invalidated``); no succeeded job produced ``kind`` (``result-not-produced``:
            a stage or format never asked for; the message names the latest job's stages and formats).
    """
    trial = get_trial(db, actor, trial_id, with_calibration=False)
    found = latest_producing(db, trial, kind)
    if found is not None:
        return found
    latest = _succeeded_jobs(db, trial).first()
    if latest is None:
        raise _not_processed(trial)
    raise ResultNotAvailable(f"trial {trial_id} was processed without {description}: process it again with "
                             "that chosen",
                             problem_type="result-not-produced", trial_id=trial_id, job_id=latest.id, kind=kind,
                             stages=list(latest.stages), export_formats=list(latest.config["export"]["formats"]))


def latest_producing(db: Session, trial: Trial, kind: str) -> TrialResults | None:
    """The results of the trial's latest succeeded job that produced the output ``kind``; ``None`` where none
    did. The trial is one the caller may see.

    Raises:
        ResultNotAvailable: that job's results were invalidated (``results-invalidated``).
    """
    for job in _succeeded_jobs(db, trial):
        if kind in (job.outputs or {}):
            return _results_of(db, trial, job)
    return None


#: The results the review reads, by name, and the output each is found by.
RESULT_OUTPUTS = {"markers": MARKERS, "joint_centres": JOINT_CENTRES, "report": REPORT, "kinematics": SUMMARY}


def result_jobs(db: Session, trial: Trial) -> dict[str, int]:
    """Which job each result of ``RESULT_OUTPUTS`` is served from ({name: job id}; a result no succeeded job
    produced is left out): the latest succeeded job that produced it, as :func:`result_artifact` finds it.
    Where they differ (a later job ran other stages or another method), the review says so."""
    found: dict[str, int] = {}
    for job in _succeeded_jobs(db, trial):
        for name, kind in RESULT_OUTPUTS.items():
            if name not in found and kind in (job.outputs or {}):
                found[name] = job.id
        if len(found) == len(RESULT_OUTPUTS):
            break
    return found


def plot_names(results: TrialResults) -> list[str]:
    """The report's plots, by name."""
    return sorted(kind for kind, artifact in results.artifacts.items()
                  if artifact.stage == REPORT and artifact.meta.get("plot"))


def f32_document(db: Session, storage: Storage, actor: Actor, trial_id: int, kind: str,
                 description: str) -> tuple[TrialResults, Path | bytes]:
    """The f32 document of ``kind`` (``markers`` or ``joint_centres``) the review reads, from the latest job that
    produced ``kind``: its export's file, or, where its export wrote none (jobs from before the format, or
    asked for other formats), the document made from the stage's stored CSV.

    Raises:
        ResultNotAvailable: as :func:`result_artifact` for the stage's output ``kind``.
    """
    results = result_artifact(db, actor, trial_id, kind, description)
    exported = results.artifacts.get(f"{kind}_f32")
    if exported is not None:
        return results, storage.local_path(exported.path)
    return results, stage_markers_f32(storage, results.artifacts[kind])
