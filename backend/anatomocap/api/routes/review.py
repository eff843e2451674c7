"""The review page's routes: where the 3D viewer of a trial is, and which frame and markers it shows.

The viewer (``anatomocap.viewer.server``) runs beside the API when the service starts it; without one,
``/viewer`` answers 503 ``viewer-unavailable`` and the page shows the plots and videos alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field

from anatomocap.api.deps import CurrentPrincipal, Db
from anatomocap.api.problems import PROBLEM_RESPONSES, ApiProblem
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, In
from anatomocap.services import trials, uploads
from anatomocap.services.errors import NotFound

if TYPE_CHECKING:
    from anatomocap.viewer.server import ReviewViewer

router = APIRouter(prefix="/trials", tags=["review"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


class ViewerOut(BaseModel):
    """The viser page showing the trial; it opens with the browser's session cookie."""

    trial_id: DbInt
    url: str


class ViewerStateIn(In):
    frame: int = Field(ge=0, description="Frame index (0-based), clamped to the trial's frames.")
    selected: list[str] = Field(default_factory=list, max_length=67, description="Marker labels shown "
                                "highlighted.")
    show_ground_truth: bool = True


class ViewerStateOut(BaseModel):
    clients: int = Field(description="How many open viewers of this browser session were moved.")


class ViewerSelectionOut(BaseModel):
    """What was selected by clicking in this browser's 3D view of the trial, and the frame it shows."""

    open: bool = Field(description="Whether this browser has the trial's 3D view open.")
    picks: int = Field(description="Clicks that changed the selection so far (a larger number is newer).")
    selected: list[str]
    frame: int | None = Field(description="The frame the view shows (null when none is open).")


def _viewer(request: Request) -> ReviewViewer:
    viewer = getattr(request.app.state, "viewer", None)
    if viewer is None:
        raise ApiProblem(503, "viewer-unavailable", "the 3D viewer is not running with this service; start "
                         "it with `anatomocap serve` (plots and videos still work)")
    return viewer


@router.get("/{trial_id}/viewer")
def get_viewer(trial_id: DbInt, request: Request, principal: CurrentPrincipal, db: Db) -> ViewerOut:
    """The address of the 3D viewer for the trial (for an iframe of the review page)."""
    trials.get_trial(db, principal.actor, trial_id)
    viewer = _viewer(request)
    return ViewerOut(trial_id=trial_id, url=viewer.page_url(request.url.hostname or "127.0.0.1", trial_id))


@router.put("/{trial_id}/viewer/state")
def put_viewer_state(trial_id: DbInt, body: ViewerStateIn, request: Request, principal: CurrentPrincipal,
                     db: Db) -> ViewerStateOut:
    """Show ``frame`` with ``selected`` highlighted in this browser's viewers of the trial (cookie sessions
    only: a bearer token has no viewer, so 0 clients)."""
    trials.get_trial(db, principal.actor, trial_id)
    viewer = _viewer(request)
    if principal.browser_session is None:
        return ViewerStateOut(clients=0)
    moved = viewer.show(principal.browser_session.id, trial_id, body.frame, tuple(body.selected),
                        body.show_ground_truth)
    return ViewerStateOut(clients=moved)


@router.get("/{trial_id}/viewer/state")
def get_viewer_state(trial_id: DbInt, request: Request, principal: CurrentPrincipal, db: Db) -> ViewerSelectionOut:
    """The markers selected by clicking in this browser's 3D view of the trial, and the frame it shows."""
    trials.get_trial(db, principal.actor, trial_id)
    viewer = _viewer(request)
    found = (viewer.selection(principal.browser_session.id, trial_id)
             if principal.browser_session is not None else None)
    if found is None:
        return ViewerSelectionOut(open=False, picks=0, selected=[], frame=None)
    return ViewerSelectionOut(open=True, picks=found.picks, selected=list(found.selected), frame=found.frame)


@router.get("/{trial_id}/videos/{camera}", response_class=FileResponse,
            responses={200: {"content": {"video/*": {}}, "description": "The stored video (range requests)."}})
def get_video(trial_id: DbInt, camera: str, request: Request, principal: CurrentPrincipal, db: Db) -> FileResponse:
    """The uploaded video of one camera of the trial, for the review page's overlay."""
    videos = dict(uploads.trial_inputs(db, principal.actor, trial_id)["videos"])
    if camera not in videos:
        raise NotFound(f"trial {trial_id}'s video of camera", camera)
    video = videos[camera]
    return FileResponse(request.app.state.storage.local_path(video.path), media_type=video.content_type,
                        content_disposition_type="inline", filename=f"trial-{trial_id}-{camera}")
