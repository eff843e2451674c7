"""The review viewer: one viser server process (``anatomocap viewer``) shared by every browser client.

A client is the viser page opened at ``/?websocket=ws://HOST:PORT/trials/ID`` (the review page embeds it in
an iframe; ``GET /api/v1/trials/{id}/viewer`` gives the address). In its websocket's opening handshake the
viewer reads the trial id from the path and the session cookie from the headers — the browser sends the
API's cookie, since the viewer is on the same host; a page of another host is refused — and checks them
exactly as the API does (``services.auth.resolve_browser_session``, then the trial through the service
layer with that user's lab; ``viewer.handshake`` hooks the check into viser's websockets server, which
sends no ``Server`` header). A client without a valid session, or asking for a trial it may not see, is
answered 403 (404 for the trial) with the reason and gets no websocket. The check runs again, with the
trial's scene loaded, when viser counts the client as connected (its first camera message); a client
refused then (its session ended meanwhile, the trial has no results) has its websocket closed with code
1008 (policy violation) and the reason, before any of the trial is sent.

Each client has its own scene (``client.scene``): the 40 virtual markers and the joint centres as points
with a stick figure, the calibration's cameras as frustums, the ground truth (when the trial has one) in
red. What it shows is the user's ``ViewerState`` of the trial in the database (``services.viewer_state``):
the review page stores the frame and the selected markers through any API process (``PUT
/trials/{id}/viewer/state``) and the viewer reads the states of its open views every ``poll_s`` seconds,
redrawing those whose ``version`` grew, so that the 3D view, the plots and the video overlay show the
same frame; the selected markers are drawn larger, in orange, with their labels. Clicking a marker in the 3D
view selects it (or deselects it) and stores the selection; the page reads it back (``GET
/trials/{id}/viewer/state``) and highlights it in the plots. Nothing is kept only in this process: a
restarted viewer shows every view as it was.
"""

from __future__ import annotations

import asyncio
import logging
import re
import threading
from dataclasses import dataclass, field
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from urllib.parse import urlsplit

import numpy as np
import viser
import viser.transforms as vtf
from sqlalchemy.exc import SQLAlchemyError
from websockets.asyncio.server import ServerConnection
from websockets.http11 import Request, Response

from anatomocap.core.camera import Camera
from anatomocap.db.base import utcnow
from anatomocap.db.models import ViewerState
from anatomocap.db.session import Database
from anatomocap.services import auth, trials, viewer_state
from anatomocap.services.common import Actor
from anatomocap.services.errors import NotFound, ServiceError
from anatomocap.services.storage import Storage
from anatomocap.services.viewer_state import ViewKey
from anatomocap.viewer.handshake import HandshakeNotHooked, checked_handshake
from anatomocap.viewer.scene import PointSet, TrialScene, load_trial_scene

log = logging.getLogger(__name__)

_TRIAL_PATH = re.compile(r"^/trials/(\d{1,12})/?$")
# Saturated, dark enough to stand out on viser's white background (issue 30: "a small, pale figure").
MARKER_RGB = (20, 75, 200)
SELECTED_RGB = (255, 120, 0)
CENTRE_RGB = (20, 130, 50)
TRUTH_RGB = (210, 25, 25)
CAMERA_RGB = (70, 70, 70)
#: Radius of a selected marker's sphere (m) and the lowest height above it (m) of its label; higher heights
#: (``label_heights_m``) stand the labels of markers close together (the two ankles: "LFALRFAL", the pelvis's
#: four markers) one above the other.
SELECTED_RADIUS_M = 0.035
LABEL_LOWEST_M = 0.06
#: The room a label takes on the screen around its anchor (px): "LPSIS" at ``font_screen_scale`` 1.3 is
#: ≈ 60 × 22 px, with a margin. A label keeps its size on the screen, so its size in the world grows with its
#: distance from the eye (``metres_per_px``): fixed world sizes let labels touch when the subject walked away.
LABEL_HALF_WIDTH_PX = 34.0
LABEL_HALF_HEIGHT_PX = 13.0
#: Metres per pixel where the client's camera is not known yet: 2.8 m away (a walk's starting view), 60°
#: field of view, a 500 px high view.
DEFAULT_METRES_PER_PX = 2 * 2.8 * np.tan(np.deg2rad(30.0)) / 500


def _clearance(anchor: np.ndarray, anchors: list[np.ndarray], half_width_m: float, half_height_m: float) -> float:
    """How far the label box at ``anchor`` is from the nearest of those at ``anchors`` (m, Z up), in box sizes:
    negative where they overlap, infinite where there are none."""
    if not anchors:
        return np.inf
    gaps = np.abs(np.asarray(anchors) - anchor)
    across = np.hypot(gaps[:, 0], gaps[:, 1]) / (2 * half_width_m)
    up = gaps[:, 2] / (2 * half_height_m)
    return float(np.maximum(across, up).min()) - 1.0


def metres_per_px(eye_m: np.ndarray, points_m: np.ndarray, fov_rad: float, image_height_px: int) -> float:
    """The size of a screen pixel (m) at the mean distance of (N, 3) ``points_m`` from the eye at ``eye_m``,
    for a perspective view of vertical field of view ``fov_rad`` and ``image_height_px`` rows (N ≥ 1)."""
    distance_m = float(np.linalg.norm(np.asarray(points_m, float) - np.asarray(eye_m, float), axis=1).mean())
    return 2 * distance_m * np.tan(fov_rad / 2) / image_height_px


def label_heights_m(points_m: np.ndarray, metres_per_px: float = DEFAULT_METRES_PER_PX) -> np.ndarray:
    """The height above each selected marker (m) of its label, so that no two labels touch: each marker in
    turn takes the lowest height (``LABEL_LOWEST_M`` + k steps) whose label box (``LABEL_HALF_WIDTH_PX``
    across in every horizontal direction, ``LABEL_HALF_HEIGHT_PX`` up and down, at ``metres_per_px``) meets no
    label placed before. As the video's labels are placed (``labelLayout.ts``), but in the world, so that it
    holds at any angle but from high above; markers far from the others keep their labels low. The step is
    1.1 box heights: a box placed before blocks at most two heights, so among 2N − 1 heights one is free.

    Args:
        points_m: (N, 3) the selected markers' positions, Z up, all finite.
        metres_per_px: the size of a screen pixel at the markers (``metres_per_px()``).

    Returns:
        (N,) heights, metres.
    """
    points_m = np.asarray(points_m, float).reshape(-1, 3)
    half_width_m, half_height_m = LABEL_HALF_WIDTH_PX * metres_per_px, LABEL_HALF_HEIGHT_PX * metres_per_px
    step_m = 2.2 * half_height_m
    anchors: list[np.ndarray] = []
    heights = np.empty(len(points_m))
    for i, point in enumerate(points_m):
        heights[i] = next(h for h in LABEL_LOWEST_M + step_m * np.arange(2 * len(points_m) - 1)
                          if _clearance(point + (0.0, 0.0, h), anchors, half_width_m, half_height_m) >= 0)
        anchors.append(point + (0.0, 0.0, heights[i]))
    return heights


class ViewerDenied(Exception):
    """The client may not see a scene: no or bad session cookie, or a malformed address."""


#: Websocket close code of a refused client (RFC 6455: policy violation).
REFUSED_CLOSE_CODE = 1008


@dataclass
class ClientView:
    """What one connected client is shown: the trial's scene, at ``frame``, with ``selected`` markers, as of
    ``version`` of the stored state of ``key`` (its user, the trial)."""

    client: viser.ClientHandle
    key: ViewKey
    scene: TrialScene
    frame: int = 0
    selected: tuple[str, ...] = ()
    show_ground_truth: bool = True
    version: int = -1
    lock: threading.Lock = field(default_factory=threading.Lock)
    #: The clickable markers, made once and moved each frame (``_draw_clickable_markers``).
    pickable: viser.BatchedMeshHandle | None = None

    def adopt(self, state: ViewerState) -> bool:
        """Take the stored state's frame (clamped to the trial), markers (those of the trial) and version, if
        it is newer than what is shown (a state read before this view's own click stored a newer one is
        stale); whether it was taken."""
        if state.version <= self.version:
            return False
        self.frame = int(np.clip(state.frame, 0, self.scene.n_frames - 1))
        self.selected = tuple(s for s in state.selected if s in self.scene.markers.names)
        self.show_ground_truth = state.show_ground_truth
        self.version = state.version
        return True


def trial_id_from_path(path: str) -> int:
    """The trial id of a websocket path ``/trials/ID``.

    Raises:
        ViewerDenied: any other path.
    """
    match = _TRIAL_PATH.match(urlsplit(path).path)
    if match is None:
        raise ViewerDenied(f"the viewer address must end in /trials/ID, not {urlsplit(path).path!r}")
    return int(match.group(1))


def check_origin(origin: str | None, host: str | None) -> None:
    """Refuse a websocket opened by a page of another host (cross-site websocket hijacking); browsers always
    send ``Origin``, other clients may leave it out.

    Raises:
        ViewerDenied: ``origin``'s host name is not the one the viewer was reached at.
    """
    if origin is None:
        return
    if urlsplit(origin).hostname != urlsplit(f"//{host or ''}").hostname:
        raise ViewerDenied(f"a page of {origin} may not open this viewer")


def session_cookie(cookie_header: str | None, cookie_name: str) -> str:
    """The value of the session cookie in a ``Cookie`` header.

    Raises:
        ViewerDenied: no such cookie (not logged in in this browser).
    """
    jar = SimpleCookie()
    try:
        jar.load(cookie_header or "")
    except CookieError as exc:
        raise ViewerDenied("the Cookie header cannot be read") from exc
    if cookie_name not in jar:
        raise ViewerDenied("not logged in: sign in to the review page first, in this browser")
    return jar[cookie_name].value


def frustum_pose(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """``(wxyz, position)`` of the camera in the world (viser frustums follow OpenCV: +z forward, +y down):
    the quaternion of R_world_from_cam and the camera centre in metres."""
    return vtf.SO3.from_matrix(camera.cam_from_world_rotation.T).wxyz, camera.center_world


#: A small octahedron (metres): each virtual marker is one, so that a click on it reaches the viewer (viser's
#: point clouds take no clicks).
_MARKER_VERTICES = 0.015 * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                                    dtype=np.float32)
_MARKER_FACES = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]],
                         dtype=np.int32)


def subject_view(points_m: np.ndarray, cameras_m: np.ndarray, *,
                 fov_rad: float = np.deg2rad(60.0)) -> tuple[np.ndarray, np.ndarray]:
    """Where to look from so that the subject fills the view: the centre of the box around all its points
    over the trial (F, K, 3 or N, 3, metres, z up), from a little above, from the horizontal direction farthest
    (in angle) from every camera of the rig (so that no frustum stands between the eye and the subject), at the
    distance where three quarters of the area walked fits ``fov_rad`` but no closer than 1.6 body heights
    (2.2 left the figure at 40 % of the view's height, issue 30).

    Returns:
        (look_at, position), metres, world frame.
    """
    points = points_m.reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    low, high = np.percentile(points, 1, axis=0), np.percentile(points, 99, axis=0)
    centre = (low + high) / 2
    area = float(np.max((high - low)[:2]))
    body = float(high[2] - low[2])
    distance = max(1.0, 0.75 * area / (2 * np.tan(fov_rad / 2)), 1.6 * body)
    azimuths = np.deg2rad(np.arange(0, 360, 5.0))
    if len(cameras_m):
        camera_azimuths = np.arctan2(cameras_m[:, 1] - centre[1], cameras_m[:, 0] - centre[0])
        gaps = np.abs(np.angle(np.exp(1j * (azimuths[:, None] - camera_azimuths[None, :]))))
        azimuth = azimuths[int(np.argmax(gaps.min(axis=1)))]
    else:
        azimuth = np.deg2rad(-45.0)
    direction = np.array([np.cos(azimuth), np.sin(azimuth), 0.25])
    return centre, centre + distance * direction / np.linalg.norm(direction)


def segments(points_m: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(S, 2, 3) bone segments of one frame's (K, 3) points, leaving out bones with a missing end."""
    if len(edges) == 0:
        return np.zeros((0, 2, 3))
    pairs = points_m[edges]
    return pairs[np.isfinite(pairs).all(axis=(1, 2))]


def nearest_to_ray(points_m: np.ndarray, origin: np.ndarray, direction: np.ndarray,
                   max_distance_m: float = 0.05) -> int | None:
    """Index of the point of (K, 3) ``points_m`` (NaN rows ignored) nearest to the ray ``origin + s *
    direction`` (s > 0), if within ``max_distance_m`` of it (perpendicular distance, metres); else None."""
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    offsets = np.asarray(points_m, dtype=float) - np.asarray(origin, dtype=float)
    along = offsets @ unit
    distance = np.linalg.norm(offsets - along[:, None] * unit, axis=1)
    distance[~np.isfinite(distance) | (along <= 0)] = np.inf
    if distance.size == 0 or not np.isfinite(distance.min()) or distance.min() > max_distance_m:
        return None
    return int(np.argmin(distance))


class ReviewViewer:
    """The viser server of the review page, for one deployment's database and storage.

    ``port`` 0 takes a free port; another port must be free (viser would quietly take the next one, where
    the API's links do not point), else ``OSError``.
    """

    def __init__(self, database: Database, storage: Storage, secret_key: bytes, cookie_name: str, *,
                 host: str = "127.0.0.1", port: int = 8001, poll_s: float = 0.02) -> None:
        self._database = database
        self._storage = storage
        self._secret_key = secret_key
        self._cookie_name = cookie_name
        self._poll_s = poll_s
        self._views: dict[int, ClientView] = {}
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        with database.sessions() as db:
            viewer_state.reset_viewers(db)
        try:
            with checked_handshake(self._handshake):
                self._server = viser.ViserServer(host=host, port=port, label="anatomocap review", verbose=False)
        except HandshakeNotHooked:
            self._server.stop()
            raise
        if port != 0 and self._server.get_port() != port:
            self._server.stop()
            raise OSError(f"port {port} is in use: the viewer cannot listen there")
        self._server.scene.set_up_direction("+z")
        self._server.on_client_connect(self._connected)
        self._server.on_client_disconnect(self._disconnected)
        self._follower = threading.Thread(target=self._follow, name="viewer-follow", daemon=True)
        self._follower.start()

    @property
    def port(self) -> int:
        return self._server.get_port()

    def stop(self) -> None:
        self._stopping.set()
        self._follower.join(timeout=5)
        self._server.stop()

    def views(self, key: ViewKey) -> list[ClientView]:
        """The open views of ``key`` (user id, trial id)."""
        with self._lock:
            return [v for v in self._views.values() if v.key == key]

    def _follow(self) -> None:
        """Every ``poll_s``: the stored states of the open views, one query; redraw those that are newer."""
        while not self._stopping.wait(self._poll_s):
            with self._lock:
                views = list(self._views.values())
            if not views:
                continue
            try:
                with self._database.sessions() as db:
                    states = viewer_state.views(db, {view.key for view in views})
            except SQLAlchemyError as exc:
                log.warning("viewer: the stored states cannot be read (%s); trying again", exc)
                continue
            for view in views:
                state = states.get(view.key)
                with view.lock:
                    if state is not None and view.adopt(state):
                        self._draw_frame(view)

    def _picked(self, view: ClientView, origin, direction) -> None:
        with view.lock:
            k = nearest_to_ray(view.scene.markers.points_m[view.frame], origin, direction)
            if k is None:
                return
            label = view.scene.markers.names[k]
            view.selected = (tuple(s for s in view.selected if s != label) if label in view.selected
                             else (*view.selected, label))
            self._draw_frame(view)
            with self._database.sessions() as db:
                view.version = viewer_state.record_pick(db, view.key, view.selected, utcnow()).version

    def _connection(self, client: viser.ClientHandle):
        # viser keeps each client's websocket connection (and so its handshake request) by client id; it
        # has no public accessor for it, nor a way to close one client.
        return self._server._websock_server._live_connections.get(client.client_id)

    def _actor(self, db, request: Request) -> tuple[Actor, int]:
        """The user of the handshake's session cookie and the trial its path names, which that user may see.

        Raises:
            ViewerDenied: a bad path, another host's page, no session cookie.
            ServiceError: the session is not valid (forged, expired, ended); the trial is not found for
                the user (unknown, another lab's).
        """
        trial_id = trial_id_from_path(request.path)
        check_origin(request.headers.get("Origin"), request.headers.get("Host"))
        cookie = session_cookie(request.headers.get("Cookie"), self._cookie_name)
        user = auth.resolve_browser_session(db, cookie, self._secret_key, utcnow()).user
        actor = Actor(user_id=user.id, role=user.role, lab_id=user.lab_id)
        trials.get_trial(db, actor, trial_id)
        return actor, trial_id

    def _check_request(self, request: Request) -> None:
        with self._database.sessions() as db:
            self._actor(db, request)

    async def _handshake(self, connection: ServerConnection, request: Request) -> Response | None:
        """The opening handshake's check: a client the API would refuse gets 403 (404: a trial it may not
        see; 503: the database cannot be read) with the reason, and no websocket."""
        try:
            await asyncio.to_thread(self._check_request, request)
        except (ViewerDenied, ServiceError) as exc:
            log.info("viewer handshake for %s refused: %s", urlsplit(request.path).path, exc)
            status = HTTPStatus.NOT_FOUND if isinstance(exc, NotFound) else HTTPStatus.FORBIDDEN
            return connection.respond(status, f"{exc}\n")
        except SQLAlchemyError as exc:
            log.warning("viewer handshake refused, the database cannot be read: %s", exc)
            return connection.respond(HTTPStatus.SERVICE_UNAVAILABLE,
                                      "the database cannot be reached; reload the page to try again\n")
        return None

    def _authorise(self, client: viser.ClientHandle) -> tuple[ViewKey, TrialScene]:
        connection = self._connection(client)
        if connection is None:
            raise ViewerDenied("the client went away")
        with self._database.sessions() as db:
            actor, trial_id = self._actor(db, connection.request)
            return (actor.user_id, trial_id), load_trial_scene(db, self._storage, actor, trial_id)

    def _refuse(self, client: viser.ClientHandle, reason: str) -> None:
        """Close the client's websocket with ``REFUSED_CLOSE_CODE`` and ``reason`` (at most 123 bytes)."""
        connection = self._connection(client)
        if connection is not None:
            text = reason.encode()[:120].decode(errors="ignore")
            asyncio.run_coroutine_threadsafe(connection.close(REFUSED_CLOSE_CODE, text),
                                             self._server._websock_server._background_event_loop)

    def _connected(self, client: viser.ClientHandle) -> None:
        try:
            key, scene = self._authorise(client)
            with self._database.sessions() as db:
                state = viewer_state.open_view(db, key, utcnow())
        except (ViewerDenied, ServiceError) as exc:
            log.info("viewer client %s refused: %s", client.client_id, exc)
            self._refuse(client, str(exc))
            return
        except SQLAlchemyError as exc:
            log.warning("viewer client %s refused, the database cannot be read: %s", client.client_id, exc)
            self._refuse(client, "the database cannot be reached; reload the page to try again")
            return
        view = ClientView(client=client, key=key, scene=scene)
        self._draw_static(view)
        with view.lock:
            view.adopt(state)
            self._draw_frame(view)
        with self._lock:
            self._views[client.client_id] = view
        if self._connection(client) is None:  # it went away meanwhile, perhaps before it was registered
            self._disconnected(client)

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            view = self._views.pop(client.client_id, None)
        if view is not None:
            with self._database.sessions() as db:
                viewer_state.close_view(db, view.key, utcnow())

    def _draw_static(self, view: ClientView) -> None:
        scene, client = view.scene, view.client
        client.scene.add_grid("/ground", width=8.0, height=8.0, plane="xy")
        for camera in scene.cameras:
            wxyz, position = frustum_pose(camera)
            width, height = camera.size_px
            client.scene.add_camera_frustum(
                f"/cameras/{camera.name}", fov=float(2 * np.arctan2(height / 2, camera.matrix[1, 1])),
                aspect=width / height, scale=0.25, color=CAMERA_RGB, wxyz=wxyz, position=position)
            client.scene.add_label(f"/cameras/{camera.name}/label", camera.name, position=(0.0, 0.0, 0.0))
        if np.isfinite(scene.markers.points_m).all(axis=-1).any():
            cameras_m = np.array([frustum_pose(c)[1] for c in scene.cameras]).reshape(-1, 3)
            centre, position = subject_view(scene.markers.points_m, cameras_m)
            # viser moves look_at along with a new position: position first, then look_at.
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = position
            client.camera.look_at = centre
        label = "SIMULATED · " if scene.simulated else ""
        client.gui.add_markdown(f"{label}trial {scene.trial_id}: {scene.n_frames} frames at "
                                f"{scene.frame_rate:g} Hz. Blue: virtual markers; green: joint centres; "
                                "red: ground truth; orange: selected.")

    def _draw_points(self, view: ClientView, name: str, points: PointSet, rgb, size: float) -> None:
        frame_points = points.points_m[view.frame]
        present = frame_points[np.isfinite(frame_points).all(axis=1)]
        view.client.scene.add_point_cloud(f"{name}/points", present.reshape(-1, 3).astype(np.float32),
                                          colors=rgb, point_size=size, point_shape="circle")
        view.client.scene.add_line_segments(f"{name}/bones", segments(frame_points, points.edges),
                                            colors=rgb, thickness=0.012)

    def _draw_clickable_markers(self, view: ClientView) -> None:
        """One clickable mesh a marker, made once for the client and moved each frame: a marker missing in the
        frame is drawn at scale 0. Made again each frame, with as many instances as markers present, the
        instanced mesh was rebuilt while the review played, and Chrome reported "GL_INVALID_OPERATION:
        glDrawElementsInstanced: Vertex shader input type does not match the type of the bound vertex
        attribute" (issue 30; its shader's instance index is an integer attribute)."""
        frame_points = view.scene.markers.points_m[view.frame]
        present = np.isfinite(frame_points).all(axis=1)
        positions = np.where(present[:, None], frame_points, 0.0).astype(np.float32)
        scales = present.astype(np.float32)
        if view.pickable is not None:
            view.pickable.batched_positions = positions
            view.pickable.batched_scales = scales
            return
        view.pickable = view.client.scene.add_batched_meshes_simple(
            "/markers/pickable", _MARKER_VERTICES, _MARKER_FACES,
            batched_wxyzs=np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (len(positions), 1)),
            batched_positions=positions, batched_scales=scales, batched_colors=MARKER_RGB)
        view.pickable.on_click(lambda event: self._picked(view, event.ray_origin, event.ray_direction))

    @staticmethod
    def _metres_per_px(view: ClientView, shown: list[tuple[str, np.ndarray]]) -> float:
        """The size of a pixel of the client's view at its selected markers (the default until the client
        has told its camera)."""
        camera = view.client.camera
        if not shown or camera.update_timestamp == 0.0:
            return DEFAULT_METRES_PER_PX
        return metres_per_px(camera.position, np.array([point for _, point in shown]), camera.fov,
                             camera.image_height)

    def _draw_frame(self, view: ClientView) -> None:
        scene = view.scene
        with view.client.atomic():
            self._draw_points(view, "/markers", scene.markers, MARKER_RGB, 0.03)
            self._draw_clickable_markers(view)
            if scene.joint_centres is not None:
                self._draw_points(view, "/joint_centres", scene.joint_centres, CENTRE_RGB, 0.035)
            if scene.ground_truth is not None:
                if view.show_ground_truth:
                    self._draw_points(view, "/ground_truth", scene.ground_truth, TRUTH_RGB, 0.02)
                else:
                    view.client.scene.remove_by_name("/ground_truth")
            view.client.scene.remove_by_name("/selected")
            names = scene.markers.names
            shown = [(label, scene.markers.points_m[view.frame, names.index(label)]) for label in view.selected]
            shown = [(label, point) for label, point in shown if np.isfinite(point).all()]
            heights_m = label_heights_m(np.array([point for _, point in shown]), self._metres_per_px(view, shown))
            for (label, point), height_m in zip(shown, heights_m, strict=True):
                view.client.scene.add_icosphere(f"/selected/{label}", radius=SELECTED_RADIUS_M,
                                                color=SELECTED_RGB, position=tuple(point))
                view.client.scene.add_line_segments(
                    f"/selected/{label}/leader", np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, height_m]]]),
                    colors=SELECTED_RGB, thickness=2.0, thickness_units="screen")
                view.client.scene.add_label(f"/selected/{label}/label", label, position=(0.0, 0.0, height_m),
                                            font_screen_scale=1.3, anchor="bottom-center")
        view.client.flush()  # now, not at the end of viser's 1/60 s message window
