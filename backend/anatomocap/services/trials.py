"""Trials: a session's recordings, each tied to its rig's calibration active at creation."""

from __future__ import annotations

from typing import Any

from sqlalchemy import exists, or_, select
from sqlalchemy.orm import Session, joinedload

from anatomocap.db.enums import CalibrationStatus, TrialKind, TrialStatus
from anatomocap.db.models import Artifact, Calibration, CaptureSession, Job, Subject, Trial, Upload, Video
from anatomocap.services import audit
from anatomocap.services.capture_sessions import get_session
from anatomocap.services.common import Actor, Page, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import Conflict, InUse, InvalidInput
from anatomocap.services.rigs import check_not_retired, get_rig

EDITABLE = frozenset({"name", "kind", "frame_rate", "notes"})

#: Loader options for a trial's own fields (what ``TrialOut`` answers, the lab scoping, the results): its
#: session and subject joined as always, of its calibration only the rig's id. The calibration's JSON columns
#: (every camera's intrinsics and extrinsics), its rig and the rig's cameras load when read, one query each,
#: instead of with every trial (issue #34: a third of the review page's server time went on them).
_OWN_FIELDS = (joinedload(Trial.calibration).load_only(Calibration.rig_id).lazyload(Calibration.rig),)


def _visible(actor: Actor, *, with_calibration: bool = True):
    statement = select(Trial).join(Trial.session).join(CaptureSession.subject)
    return scoped(statement if with_calibration else statement.options(*_OWN_FIELDS), actor, Subject.lab_id)


def create_trial(db: Session, actor: Actor, *, session_id: int, rig_id: int, kind: TrialKind, name: str,
                 frame_rate: float | None, notes: str) -> Trial:
    """A trial of a session on a rig, linked to the rig's active calibration now.

    Raises:
        NotFound: the session or the rig is not the actor's lab's.
        InvalidInput: (admins) the rig and the session belong to different labs (``lab-mismatch``).
        Conflict: the rig is retired (``rig-retired``) or has no active calibration (``no-active-calibration``).
    """
    session = get_session(db, actor, session_id)
    rig = get_rig(db, actor, rig_id)
    check_not_retired(rig)
    if rig.lab_id != session.subject.lab_id:
        raise InvalidInput(f"rig {rig.id} and session {session.id} belong to different labs",
                           problem_type="lab-mismatch", rig_id=rig.id, session_id=session.id)
    calibration = db.scalar(select(Calibration).where(Calibration.rig_id == rig.id,
                                                      Calibration.status == CalibrationStatus.active))
    if calibration is None:
        raise Conflict(f"rig {rig.name!r} has no active calibration; upload and activate one first",
                       problem_type="no-active-calibration", rig_id=rig.id)
    trial = Trial(session=session, calibration=calibration, kind=kind, name=name, frame_rate=frame_rate,
                  notes=notes, status=TrialStatus.created, created_by_id=actor.user_id)
    db.add(trial)
    db.flush()
    audit.record(db, actor, "create", "trial", trial.id, rig.lab_id, session_id=session.id,
                 calibration_id=calibration.id, kind=kind.value)
    db.commit()
    return trial


def get_trial(db: Session, actor: Actor, trial_id: int, *, with_calibration: bool = True) -> Trial:
    """The trial, if the actor's lab's (else ``NotFound``). ``with_calibration=False`` loads only its own fields
    (``_OWN_FIELDS``): for callers that read its calibration's content, if at all, while the session is open
    (a detached trial's unloaded attributes cannot load)."""
    return one_or_not_found(db, _visible(actor, with_calibration=with_calibration).where(Trial.id == trial_id),
                            "trial", trial_id)


def list_trials(db: Session, actor: Actor, *, session_id: int | None, subject_id: int | None,
                status: TrialStatus | None, kind: TrialKind | None, name: str | None, limit: int,
                offset: int) -> Page[Trial]:
    """Trials newest first, filtered by session, subject, status, kind and name substring; their own fields
    (``_OWN_FIELDS``)."""
    statement = narrowed(_visible(actor, with_calibration=False),
                         {Trial.session_id: session_id, CaptureSession.subject_id: subject_id, Trial.status: status,
                          Trial.kind: kind}, containing={Trial.name: name})
    return paginate(db, statement.order_by(Trial.id.desc()), limit, offset)


def update_trial(db: Session, actor: Actor, trial_id: int, changes: dict[str, Any]) -> Trial:
    trial = get_trial(db, actor, trial_id)
    if audit.updated(db, actor, "trial", trial, trial.session.subject.lab_id, changes, EDITABLE):
        db.commit()
    return trial


def delete_trial(db: Session, actor: Actor, trial_id: int) -> None:
    """Delete a trial that has no files or jobs yet. Raises ``InUse`` (``in-use``) otherwise."""
    trial = get_trial(db, actor, trial_id)
    has_data = db.scalar(select(or_(*(exists().where(model.trial_id == trial.id)
                                      for model in (Video, Upload, Artifact, Job)))))
    if has_data:
        raise InUse("trial", trial.id, f"trial {trial.id} has videos, uploads, results or jobs; it cannot be deleted")
    audit.record(db, actor, "delete", "trial", trial.id, trial.session.subject.lab_id)
    db.delete(trial)
    db.commit()
