"""A trial's joint kinematics, from its latest succeeded job that ran the ``kinematics`` stage
(``POST /trials/{id}/process`` with ``{"stages": ["kinematics"]}``; needs the subject's height and mass).

``GET /trials/{id}/kinematics`` answers the summary document (``anatomocap-kinematics`` version 1), shaped
for charts:

- ``coordinates`` {name: {``range_deg`` [min, max], ``rmse_deg`` and ``bias_deg`` (mean difference; both
  null without a reference)}},
  ``mean_rmse_deg``;
- ``time_s`` [F] and ``angles_deg`` {coordinate: [F]} (degrees; pelvis translations only in ``ik.mot``);
- ``ik_residuals_mm`` {``per_marker`` {name: {mean, rms, max}}, ``mean``, ``max``};
- ``static``: how the model was scaled (``source`` ``static-trial`` | ``standing-window`` | ``dynamic-trial``,
  tried in that order; ``description``, a sentence; ``start_s``, ``end_s``, ``mean_speed_m_s``, ``trial_id``
  of the static trial or null; ``solved_deg`` and ``measured_deg``, hip, knee and ankle of the solved static
  pose and of the static frames measured from their markers; ``pelvis_widths_mm`` of the static trial and the
  trial; ``limits`` {posture_deg, pelvis_mismatch_mm, min_duration_s} the warnings check them against; for
  ``dynamic-trial`` also ``frames_used``,
  ``segments`` {measurement: {scale, pairs}} and ``expected_error`` {mean_rmse_deg, per_coordinate, source},
  measured on a SIMULATED walk);
- ``gait``: ``walking``, ``note``, ``events`` {right, left: {heel_strike_s, toe_off_s}, method, direction,
  pelvis_speed_m_s}, ``spatiotemporal`` {right, left: {cycles, stride_time_s, cadence_steps_per_min,
  speed_m_s, stride_length_m, step_length_m, stance_share_percent: {mean, sd, n} or null}}, ``curves``
  {coordinate: {right, left: {mean_deg[101], sd_deg[101], cycles}, ground_truth?: {right, left}}};
- ``expected_error``: the error to expect of each angle {measured, mean_rmse_deg, per_coordinate {name:
  {rmse_deg, bias_deg, recording}}, source, method, note}, from the kinematics benchmark (SIMULATED video of
  real recordings against marker-based IK); ``warnings`` [{type ``bent-static`` (``source`` measured |
  solved) | ``static-not-still`` | ``static-markers-differ`` | ``static-too-short``, detail, …}]: the static
  pose bent beyond the limit, moving or shorter than 1 s, or its markers placed apart from the trial's, named;
- ``marker_set``, ``model``, ``subject``, ``frames``, ``frame_rate``, ``ik_seconds``, ``ik_ms_per_frame``,
  ``simulated``.

Files: ``…/kinematics/ik.mot`` (OpenSim motion, degrees), ``…/kinematics/ik.trc`` (the markers IK solved, turned to
face the model's +X), ``…/kinematics/scaled.osim``,
``…/kinematics/gait.json`` (the ``gait`` member with ``expected_error`` and ``warnings``),
``…/kinematics/plots`` and ``…/kinematics/plots/{name}`` (PNG). 404 problem ``not-processed`` /
``result-not-produced`` as for the other results.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse

from anatomocap.api.deps import CurrentActor, Db
from anatomocap.api.problems import PROBLEM_RESPONSES
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.common import DbInt
from anatomocap.api.schemas.documents import GaitFile, KinematicsDocument
from anatomocap.services import results
from anatomocap.services.stages.kinematics import GAIT, MOT, OSIM, PLOT_PREFIX, SUMMARY, TRC

router = APIRouter(prefix="/trials", tags=["kinematics"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)


def _file(request: Request, artifact, filename: str, attachment: bool) -> FileResponse:
    return FileResponse(request.app.state.storage.local_path(artifact.path), media_type=artifact.content_type,
                        filename=filename, content_disposition_type="attachment" if attachment else "inline")


def _artifact(request: Request, db, actor, trial_id: int, kind: str, filename: str, attachment: bool = True):
    found = results.result_artifact(db, actor, trial_id, kind, f"kinematics ({kind})")
    return _file(request, found.artifacts[kind], f"trial-{trial_id}-{filename}", attachment)


@router.get("/{trial_id}/kinematics", response_class=FileResponse,
            responses={200: {"model": KinematicsDocument, "description": "The kinematics summary."}})
def get_kinematics(trial_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> FileResponse:
    """The kinematics summary (its shape: ``schemas.documents.KinematicsDocument``, this module's docstring)."""
    return _artifact(request, db, actor, trial_id, SUMMARY, "kinematics.json", attachment=False)


@router.get("/{trial_id}/kinematics/ik.mot", response_class=FileResponse,
            responses={200: {"content": {"text/plain": {}}, "description": "OpenSim motion (degrees)."}})
def get_motion(trial_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> FileResponse:
    return _artifact(request, db, actor, trial_id, MOT, "ik.mot")


@router.get("/{trial_id}/kinematics/ik.trc", response_class=FileResponse,
            responses={200: {"content": {"text/plain": {}}, "description": (
                "The markers IK solved (mm, OpenSim's Y-up axes, turned to face the model's +X: the summary's "
                "heading), the TRC to view ik.mot with.")}})
def get_ik_markers(trial_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> FileResponse:
    return _artifact(request, db, actor, trial_id, TRC, "ik.trc")


@router.get("/{trial_id}/kinematics/scaled.osim", response_class=FileResponse,
            responses={200: {"content": {"application/xml": {}}, "description": "The scaled OpenSim model."}})
def get_model(trial_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> FileResponse:
    return _artifact(request, db, actor, trial_id, OSIM, "scaled.osim")


@router.get("/{trial_id}/kinematics/gait.json", response_class=FileResponse,
            responses={200: {"model": GaitFile, "description": "The gait report with the angles' expected "
                                                          "error and the static pose's warnings."}})
def get_gait(trial_id: DbInt, request: Request, actor: CurrentActor, db: Db) -> FileResponse:
    return _artifact(request, db, actor, trial_id, GAIT, "gait.json", attachment=False)


def _plots(found) -> list[str]:
    return sorted(k.removeprefix(PLOT_PREFIX) for k in found.artifacts if k.startswith(PLOT_PREFIX))


@router.get("/{trial_id}/kinematics/plots")
def list_kinematics_plots(trial_id: DbInt, actor: CurrentActor, db: Db) -> list[str]:
    """Names of the kinematics plots (``angles``; ``gait_curves`` for a walk)."""
    return _plots(results.result_artifact(db, actor, trial_id, SUMMARY, "kinematics"))


@router.get("/{trial_id}/kinematics/plots/{name}", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}}, "description": "The plot."}})
def get_kinematics_plot(trial_id: DbInt, name: str, request: Request, actor: CurrentActor, db: Db) -> FileResponse:
    found = results.result_artifact(db, actor, trial_id, SUMMARY, "kinematics")
    if name not in _plots(found):
        raise results.ResultNotAvailable(f"trial {trial_id}'s kinematics has no plot {name!r}; it has "
                                         f"{_plots(found)}", problem_type="not-found", plot=name)
    return _file(request, found.artifacts[PLOT_PREFIX + name], f"trial-{trial_id}-{name}.png", False)
