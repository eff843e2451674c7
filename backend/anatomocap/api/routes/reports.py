"""A session's report: ``GET /sessions/{id}/report`` (JSON, ``SessionReportOut``) and ``…/report.pdf`` (the
document to file, ``io.report_pdf``), both with ``?compare_to=SESSION_ID`` for another visit of the same
subject; ``PUT …/report/left-out`` (the trials a clinician leaves out) and ``PUT /sessions/{id}/reference`` (a
lab manager marks the session as one of the lab's reference group, whose cycles make the band).

Problems: another lab's or an unknown session 404 ``not-found``; no walking trial with kinematics 409
``report-not-ready`` naming what to process first; ``compare_to`` the session itself or another subject's 422
``invalid-compare``; a clinician marking the reference group 403 ``forbidden``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from anatomocap.api.deps import CurrentActor, Db
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt
from anatomocap.api.schemas.reports import LeftOutTrials, LeftOutTrialsOut, ReferenceMembership, SessionReportOut
from anatomocap.api.schemas.subjects import SessionOut
from anatomocap.io.report_pdf import report_pdf
from anatomocap.services import reports

router = APIRouter(prefix="/sessions", tags=["reports"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)

CompareTo = Annotated[DbInt | None, Query(description="Another session of the same subject, shown beside it.")]


def _report(request: Request, db, actor, session_id: int, compare_to: int | None) -> SessionReportOut:
    return SessionReportOut.model_validate(
        reports.session_report(db, request.app.state.storage, actor, session_id, compare_to))


@router.get("/{session_id}/report")
def get_session_report(session_id: DbInt, request: Request, actor: CurrentActor, db: Db,
                       compare_to: CompareTo = None) -> SessionReportOut:
    """The session report (``schemas.reports``: units and fields)."""
    return _report(request, db, actor, session_id, compare_to)


@router.get("/{session_id}/report.pdf", response_class=Response,
            responses={200: {"content": {"application/pdf": {}}, "description": "The report, A4."}})
def get_session_report_pdf(session_id: DbInt, request: Request, actor: CurrentActor, db: Db,
                           compare_to: CompareTo = None) -> Response:
    """The session report as a PDF to file: A4, the subject, date and lab on every page, page numbers."""
    report = _report(request, db, actor, session_id, compare_to)
    return Response(report_pdf(report.model_dump(mode="json")), media_type="application/pdf",
                    headers={"Content-Disposition": f'attachment; filename="session-{session_id}-report.pdf"'})


@router.put("/{session_id}/report/left-out")
def put_left_out_trials(session_id: DbInt, body: LeftOutTrials, actor: CurrentActor, db: Db) -> LeftOutTrialsOut:
    """The trials the report leaves out (the list replaces the stored one; the others are included)."""
    return LeftOutTrialsOut(session_id=session_id,
                            trial_ids=reports.set_left_out(db, actor, session_id, body.trial_ids))


@router.put("/{session_id}/reference")
def put_reference_membership(session_id: DbInt, body: ReferenceMembership, actor: CurrentActor,
                             db: Db) -> SessionOut:
    """Mark the session as one of the lab's reference group, or not (lab managers and admins)."""
    return SessionOut.model_validate(reports.set_reference(db, actor, session_id, body.in_reference_group))
