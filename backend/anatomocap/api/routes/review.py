"""The review page's routes: where the 3D viewer of a trial is, and which frame and markers it shows.

The viewer (``anatomocap viewer``, a process of its own; ``anatomocap serve`` starts one) is driven through
the database: ``PUT /viewer/state`` stores what the page shows (``services.viewer_state``), the viewer
follows it and stores the selections made by clicking in 3D, which ``GET /viewer/state`` reads, so any API
process can serve the page. Without a viewer port in the settings ``/viewer`` answers 503
``viewer-unavailable`` and the page shows the plots and videos alone.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field

from anatomocap.api.deps import CurrentPrincipal, Db
from anatomocap.api.problems import PROBLEM_JSON, PROBLEM_RESPONSES, ApiProblem, Problem
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt, In, Label
from anatomocap.db.base import utcnow
from anatomocap.services import trials, uploads, viewer_state
from anatomocap.services.errors import NotFound

router = APIRouter(prefix="/trials", tags=["review"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)

MarkerLabel = Annotated[Label, Field(min_length=1, max_length=64)]


class ViewerOut(BaseModel):
    """The viser page showing the trial; it opens with the browser's session cookie."""

    trial_id: DbInt
    url: str


class ViewerStateIn(In):
    frame: int = Field(ge=0, le=2**31 - 1, description="Frame index (0-based), clamped to the trial's frames.")
    selected: list[MarkerLabel] = Field(default_factory=list, max_length=67, description="Marker labels shown "
                                        "highlighted (labels that are not markers of the trial are ignored).")
    show_ground_truth: bool = True


class ViewerStateOut(BaseModel):
    clients: int = Field(description="How many 3D views of the trial this user has open (they follow the "
                         "stored state).")


class ViewerSelectionOut(BaseModel):
    """The selection and frame of this user's 3D view of the trial, as the page or a click in 3D set them last."""

    open: bool = Field(description="Whether this user has the trial's 3D view open.")
    picks: int = Field(description="Clicks that changed the selection so far (a larger number is newer).")
    selected: list[str]
    frame: int | None = Field(description="The frame last asked for (the view shows it clamped to the trial's "
                                          "frames); null when the trial's 3D view was never opened.")


def viewer_url(host: str, port: int, trial_id: int) -> str:
    """The viser page showing ``trial_id``, for a browser that reached the API at ``host``."""
    return f"http://{host}:{port}/?websocket=ws://{host}:{port}/trials/{trial_id}&hideViserLogo"


@router.get("/{trial_id}/viewer", responses={503: {"model": Problem, "content": {PROBLEM_JSON: {}},
                                                  "description": "No 3D viewer is configured."}})
def get_viewer(trial_id: DbInt, request: Request, principal: CurrentPrincipal, db: Db) -> ViewerOut:
    """The address of the 3D viewer for the trial (for an iframe of the review page)."""
    trials.get_trial(db, principal.actor, trial_id)
    port = request.app.state.settings.viewer_port
    if port is None:
        raise ApiProblem(503, "viewer-unavailable", "no 3D viewer is configured for this service (set "
                         "ANATOMOCAP_VIEWER_PORT to the port of `anatomocap viewer`; plots and videos still work)")
    return ViewerOut(trial_id=trial_id, url=viewer_url(request.url.hostname or "127.0.0.1", port, trial_id))


@router.put("/{trial_id}/viewer/state")
def put_viewer_state(trial_id: DbInt, body: ViewerStateIn, principal: CurrentPrincipal, db: Db) -> ViewerStateOut:
    """Show ``frame`` with ``selected`` highlighted in this user's 3D views of the trial: stored, so that a
    view opened later (or a restarted viewer) shows it too."""
    state = viewer_state.write_view(db, principal.actor, trial_id, frame=body.frame, selected=body.selected,
                                    show_ground_truth=body.show_ground_truth, now=utcnow())
    return ViewerStateOut(clients=state.viewers)


@router.get("/{trial_id}/viewer/state")
def get_viewer_state(trial_id: DbInt, principal: CurrentPrincipal, db: Db) -> ViewerSelectionOut:
    """The markers selected in this user's 3D view of the trial (``picks`` grows with each click in 3D) and
    the frame last asked for."""
    state = viewer_state.read_view(db, principal.actor, trial_id)
    if state is None:
        return ViewerSelectionOut(open=False, picks=0, selected=[], frame=None)
    return ViewerSelectionOut(open=state.viewers > 0, picks=state.picks, selected=state.selected, frame=state.frame)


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
