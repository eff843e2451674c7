"""The audit log, for lab managers (their lab) and admins (everything)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from anatomocap.api.deps import Db, ManagerActor, PageWindow
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.trials import AuditOut
from anatomocap.services import audit

router = APIRouter(prefix="/audit-log", tags=["audit"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


@router.get("")
def list_audit_log(actor: ManagerActor, db: Db, window: PageWindow,
                   target_type: Annotated[str | None, Query(max_length=32, examples=["subject"])] = None,
                   target_id: DbInt | None = None, user_id: DbInt | None = None) -> Page[AuditOut]:
    """Entries newest first."""
    page = audit.list_entries(db, actor, target_type=target_type, target_id=target_id, user_id=user_id,
                              limit=window.limit, offset=window.offset)
    return page_of(AuditOut, page)
