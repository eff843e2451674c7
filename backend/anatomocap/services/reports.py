"""The session report (``/sessions/{id}/report``): a session's walking trials with kinematics, their gait
reports pooled (``core.gait_pooling``), the lab's reference band, data quality per trial, and another visit of
the same subject compared; and the two choices that shape it, a trial left out and a session marked as one of
the lab's reference group.

Every number comes from the trials' own stored ``gait.json`` (the kinematics stage's ``kinematics_gait``
output of the latest succeeded job that produced it), the kinematics summary and, where the trial was
processed with the ``report`` stage, its trial report; the document's shape is
``api.schemas.reports.SessionReportOut``.
"""

from __future__ import annotations

import datetime as dt
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from anatomocap.core import gait_pooling
from anatomocap.core.gait import SIDES
from anatomocap.db.enums import Role, TrialKind
from anatomocap.db.models import Artifact, CaptureSession, Lab, Subject, Trial
from anatomocap.pipeline.kinematics.marker_sets import resource
from anatomocap.services import audit
from anatomocap.services.capture_sessions import get_session
from anatomocap.services.common import Actor
from anatomocap.services.errors import Conflict, InvalidInput
from anatomocap.services.results import ResultNotAvailable, latest_producing
from anatomocap.services.stages.base import REPORT
from anatomocap.services.stages.kinematics import GAIT, SUMMARY
from anatomocap.services.storage import Storage

REPORT_FORMAT = "anatomocap-session-report"

#: The benchmark tables the report quotes where the lab has no figures of its own: the expected error of the
#: angles against marker-based IK, and the smallest change of a gait parameter the measurement resolves.
MARKERLESS_ERROR = ("anatomocap.pipeline.kinematics", "data/markerless_error.json")

NOTES = (
    "Step width is not measured: the gait report has no mediolateral foot placement.",
    "The model's knee and ankle have one degree of freedom each: their curves are sagittal only.",
)


class ReportNotReady(Conflict, type="report-not-ready", title="Report not ready"):
    """The session has no walking trial with kinematics: ``to_process`` names the trials to process first."""


class InvalidCompare(InvalidInput, type="invalid-compare"):
    """``compare_to`` is the session itself or another subject's session."""


@dataclass(frozen=True)
class UsedTrial:
    """A walking trial the report uses: its kinematics summary, gait report and trial report (if any)."""

    trial: Trial
    summary: dict[str, Any]
    gait: dict[str, Any]
    trial_report: dict[str, Any] | None


@dataclass(frozen=True)
class SessionTrials:
    """A session, the rows of its trials table and the trials the report uses."""

    session: CaptureSession
    rows: list[dict[str, Any]]
    used: list[UsedTrial]


def _json(storage: Storage, artifact: Artifact) -> dict[str, Any]:
    return json.loads(storage.local_path(artifact.path).read_text(encoding="utf-8"))


def _row(trial: Trial, status: str, reason: str | None, job_id: int | None = None,
         gait: dict[str, Any] | None = None) -> dict[str, Any]:
    spatiotemporal = (gait or {}).get("spatiotemporal") or {}
    return {"id": trial.id, "name": trial.name, "kind": trial.kind.value, "status": status,
            "left_out": trial.left_out_of_report, "reason": reason, "job_id": job_id,
            "cycles": {side: (spatiotemporal.get(side) or {}).get("cycles", 0) for side in SIDES}}


def _trial_report(db: Session, storage: Storage, trial: Trial) -> dict[str, Any] | None:
    try:
        found = latest_producing(db, trial, REPORT)
    except ResultNotAvailable:
        return None
    return None if found is None else _json(storage, found.artifacts[REPORT])


def session_trials(db: Session, storage: Storage, session: CaptureSession) -> SessionTrials:
    """The session's trials (by id) with what the report makes of each (``ReportTrial``), and those it uses:
    walks with kinematics a clinician did not leave out."""
    rows, used = [], []
    for trial in db.scalars(select(Trial).where(Trial.session_id == session.id).order_by(Trial.id)):
        if trial.kind is TrialKind.static:
            rows.append(_row(trial, "static", "the scaling pose"))
            continue
        try:
            found = latest_producing(db, trial, GAIT)
        except ResultNotAvailable as exc:
            rows.append(_row(trial, "not-processed", exc.detail))
            continue
        if found is None:
            rows.append(_row(trial, "not-processed", "no kinematics yet: process it with the kinematics stage"))
            continue
        gait = _json(storage, found.artifacts[GAIT])
        if not gait["walking"]:
            rows.append(_row(trial, "not-a-walk", gait["note"], found.job.id, gait))
        elif trial.left_out_of_report:
            rows.append(_row(trial, "left-out", "left out of the report by a clinician", found.job.id, gait))
        else:
            rows.append(_row(trial, "used", None, found.job.id, gait))
            used.append(UsedTrial(trial, _json(storage, found.artifacts[SUMMARY]), gait,
                                  _trial_report(db, storage, trial)))
    return SessionTrials(session, rows, used)


def _ready(data: SessionTrials) -> SessionTrials:
    """``data`` if it has a trial to report, else ``ReportNotReady`` saying what to process first."""
    if data.used:
        return data
    session_id = data.session.id
    waiting = [row for row in data.rows if row["status"] == "not-processed"]
    if waiting:
        names = ", ".join(f"{row['id']} ({row['name'] or row['kind']})" for row in waiting)
        detail = (f"session {session_id} has no walking trial with kinematics yet: process trial"
                  f"{'s' if len(waiting) > 1 else ''} {names} with the kinematics stage first (the subject's "
                  "height and mass are needed)")
    elif any(row["status"] == "left-out" for row in data.rows):
        detail = f"session {session_id}'s walking trials are all left out of the report: include one"
    else:
        detail = (f"session {session_id} has no walking trial: add a dynamic trial of the subject walking and "
                  "process it with the kinematics stage")
    raise ReportNotReady(detail, session_id=session_id, to_process=[row["id"] for row in waiting])


def _reference_sessions(db: Session, lab_id: int) -> list[CaptureSession]:
    return list(db.scalars(select(CaptureSession).join(CaptureSession.subject)
                           .where(Subject.lab_id == lab_id, CaptureSession.in_reference_group)
                           .order_by(CaptureSession.date, CaptureSession.id)))


def reference_group(groups: Sequence[SessionTrials], this_session_id: int) -> tuple[dict[str, Any],
                                                                                    dict[str, dict[str, Any]]]:
    """The lab's reference group (``ReferenceGroupOut``) and its bands by coordinate
    (``gait_pooling.reference_bands``) from the group's sessions."""
    with_cycles = [g for g in groups if g.used]
    bands = gait_pooling.reference_bands([[u.gait for u in g.used] for g in with_cycles])
    cycles = sum(row["cycles"][side] for g in with_cycles for row in g.rows if row["status"] == "used"
                 for side in SIDES)
    subjects = len({g.session.subject_id for g in with_cycles})
    if not with_cycles:
        note = ("The lab has no reference group yet: a lab manager marks sessions as its reference group, and "
                "their cycles make the band." if not groups else
                f"The lab's reference group ({len(groups)} session{'s' if len(groups) > 1 else ''}) has no walking "
                "trial with kinematics yet: no band.")
    else:
        note = (f"Reference band: mean ± SD of {cycles} cycles (both sides) from {len(with_cycles)} session"
                f"{'s' if len(with_cycles) > 1 else ''} of {subjects} subject{'s' if subjects > 1 else ''}.")
    group = {"exists": bool(with_cycles), "sessions": len(with_cycles), "subjects": subjects, "cycles": cycles,
             "includes_this_session": any(g.session.id == this_session_id for g in with_cycles), "note": note}
    return group, bands


def _markerless_error() -> dict[str, Any]:
    return json.loads(resource(*MARKERLESS_ERROR).read_text(encoding="utf-8"))


def _calibration(trial: Trial) -> dict[str, Any]:
    calibration = trial.calibration
    quality = calibration.quality or {}
    rms = [c["rms_px"] for c in quality.get("cameras", []) if isinstance(c.get("rms_px"), int | float)]
    held_out = (quality.get("held_out_3d_error") or {}).get("mean_mm")
    return {"id": calibration.id, "method": calibration.method, "status": calibration.status.value,
            "reprojection_rms_px": round(float(np.mean(rms)), 3) if rms else None,
            "held_out_error_mm": None if held_out is None else round(float(held_out), 2)}


def quality(used: UsedTrial, error_tables: dict[str, Any]) -> dict[str, Any]:
    """``TrialQuality`` of one trial the report uses."""
    summary, report = used.summary, used.trial_report or {}
    overall = ((report.get("triangulation_quality") or {}).get("overall")) or {}
    coverage = report.get("calibration_coverage") or {}
    static = summary["static"]
    expected = error_tables["angles"]["marker_sets"].get(summary["marker_set"], {}).get(static["source"])
    return {
        "trial_id": used.trial.id,
        "marker_set": report.get("marker_set"),
        "kinematics_marker_set": summary["marker_set"],
        "reconstructed_share": (round(overall["reconstructed"] / overall["n_samples"], 4)
                                if overall.get("n_samples") else None),
        "share_uncovered": coverage.get("share_uncovered"),
        "ik_residual_mean_mm": summary["ik_residuals_mm"]["mean"],
        "ik_residual_max_mm": summary["ik_residuals_mm"]["max"],
        "scaling": static["source"],
        "scaling_description": static["description"],
        "calibration": _calibration(used.trial),
        "expected_angle_error": (None if expected is None else
                                 {"mean_rmse_deg": expected, "source": error_tables["angles"]["source"]}),
        "simulated": summary["simulated"],
    }


def _mdc_note(rows: Sequence[dict[str, Any]], dof: int, error_tables: dict[str, Any]) -> tuple[str, str]:
    """The MDCs' source overall (the rows' where they share one, else ``mixed``) and a sentence on them."""
    sources = {row["mdc_source"] for row in rows}
    notes = []
    if "lab-repeated-trials" in sources:
        notes.append(f"MDC95 = 1.96 × √2 × SEM, the SEM the within-session SD of the trial means of the lab's "
                     f"repeated walks (these two sessions and the reference group; {dof} degree"
                     f"{'s' if dof > 1 else ''} of freedom at most)")
    if "benchmark" in sources:
        notes.append(f"where the lab has no repeated walks, the benchmark's figure: "
                     f"{error_tables['gait_parameters']['source']}")
    if "unavailable" in sources:
        notes.append("no MDC where neither gives one")
    note = "; ".join(notes)
    return (next(iter(sources)) if len(sources) == 1 else "mixed"), note[0].upper() + note[1:] + "."


def _session_out(session: CaptureSession) -> dict[str, Any]:
    return {"id": session.id, "date": session.date, "condition": session.condition,
            "assistive_device": session.assistive_device, "notes": session.notes,
            "in_reference_group": session.in_reference_group}


def _other_session(db: Session, actor: Actor, session: CaptureSession, compare_to: int) -> CaptureSession:
    if compare_to == session.id:
        raise InvalidCompare(f"compare_to is session {session.id} itself: choose another session of subject "
                             f"{session.subject.code}", session_id=session.id, compare_to=compare_to)
    other = get_session(db, actor, compare_to)
    if other.subject_id != session.subject_id:
        raise InvalidCompare(f"session {compare_to} is of subject {other.subject.code}, not of "
                             f"{session.subject.code}: compare visits of the same subject",
                             session_id=session.id, compare_to=compare_to)
    return other


def session_report(db: Session, storage: Storage, actor: Actor, session_id: int,
                   compare_to: int | None = None) -> dict[str, Any]:
    """The session report (``SessionReportOut``), compared with session ``compare_to`` when given.

    Raises:
        NotFound: unknown or another lab's session (or ``compare_to``).
        InvalidCompare: ``compare_to`` is the session itself or another subject's.
        ReportNotReady: the session (or ``compare_to``) has no walking trial with kinematics to report.
    """
    session = get_session(db, actor, session_id)
    other_session = None if compare_to is None else _other_session(db, actor, session, compare_to)
    data = _ready(session_trials(db, storage, session))
    subject = session.subject
    group_data = [data if g.id == session.id else session_trials(db, storage, g)
                  for g in _reference_sessions(db, subject.lab_id)]
    group, bands = reference_group(group_data, session.id)
    error_tables = _markerless_error()
    this_parameters = gait_pooling.parameter_rows([u.gait for u in data.used])
    comparison = None
    if other_session is not None:
        other = _ready(session_trials(db, storage, other_session))
        other_gaits = [u.gait for u in other.used]
        other_parameters = gait_pooling.parameter_rows(other_gaits)
        repeated = {s.session.id: [u.gait for u in s.used] for s in (data, other, *group_data) if len(s.used) >= 2}
        rows, dof = gait_pooling.parameter_differences(this_parameters, other_parameters, list(repeated.values()),
                                                       error_tables["gait_parameters"]["parameters"])
        source, note = _mdc_note(rows, dof, error_tables)
        comparison = {"other": {"session": _session_out(other_session), "trials": other.rows,
                                "parameters": other_parameters, "curves": gait_pooling.curve_sets(other_gaits)},
                      "differences": rows, "mdc_source": source, "mdc_note": note}
    return {
        "format": REPORT_FORMAT,
        "version": 1,
        "generated_at": dt.datetime.now(dt.UTC),
        "lab": {"id": subject.lab_id, "name": db.get(Lab, subject.lab_id).name},
        "subject": {"id": subject.id, "code": subject.code, "sex": None if subject.sex is None else subject.sex.value,
                    "birth_year": subject.birth_year,
                    "age_years": None if subject.birth_year is None else session.date.year - subject.birth_year,
                    "height_m": subject.height_m, "mass_kg": subject.mass_kg},
        "session": _session_out(session),
        "trials": data.rows,
        "parameters": this_parameters,
        "curves": gait_pooling.curve_sets([u.gait for u in data.used], bands),
        "reference_group": group,
        "quality": [quality(u, error_tables) for u in data.used],
        "comparison": comparison,
        "notes": list(NOTES),
    }


def set_left_out(db: Session, actor: Actor, session_id: int, trial_ids: Sequence[int]) -> list[int]:
    """Leave ``trial_ids`` (the session's trials) out of its report and include the others; returns the ids
    left out, sorted.

    Raises:
        NotFound: unknown or another lab's session.
        InvalidInput: an id that is not one of the session's trials.
    """
    session = get_session(db, actor, session_id)
    trials = {t.id: t for t in db.scalars(select(Trial).where(Trial.session_id == session.id))}
    unknown = sorted(set(trial_ids) - set(trials))
    if unknown:
        raise InvalidInput(f"trial{'s' if len(unknown) > 1 else ''} {', '.join(map(str, unknown))} "
                           f"{'are' if len(unknown) > 1 else 'is'} not in session {session_id}; its trials are "
                           f"{sorted(trials) or 'none'}", session_id=session_id, trial_ids=unknown)
    left_out = sorted(set(trial_ids))
    changed = [t for t in trials.values() if t.left_out_of_report != (t.id in left_out)]
    for trial in changed:
        trial.left_out_of_report = trial.id in left_out
    if changed:
        audit.record(db, actor, "update", "session", session.id, session.subject.lab_id,
                     report_left_out=left_out)
        db.commit()
    return left_out


def set_reference(db: Session, actor: Actor, session_id: int, in_reference_group: bool) -> CaptureSession:
    """Mark the session as one of its lab's reference group, or not (lab managers and admins).

    Raises:
        PermissionDenied: a clinician.
        NotFound: unknown or another lab's session.
    """
    actor.require(Role.admin, Role.lab_manager)
    session = get_session(db, actor, session_id)
    if audit.updated(db, actor, "session", session, session.subject.lab_id,
                     {"in_reference_group": in_reference_group}, {"in_reference_group"}):
        db.commit()
    return session
