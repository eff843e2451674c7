"""The review viewer against a real API and viser server: the same session-cookie check as the API, lab
scoping, the trial's scene read through the services, and the review page driving its frame."""

from __future__ import annotations

from datetime import timedelta

import msgspec
import numpy as np
import pytest
import viser
from sqlalchemy import select
from viser import _messages
from websockets.sync.client import connect

from anatomocap.core.camera import Camera
from anatomocap.core.joint_centres import JOINT_CENTRE_NAMES
from anatomocap.core.markerset import RRIS40_LABELS
from anatomocap.db.base import utcnow
from anatomocap.db.enums import Role
from anatomocap.db.models import BrowserSession, User, ViewerState
from anatomocap.services import labs, users
from anatomocap.viewer.probe import (
    PROTOCOL,
    cookie_header,
    handshake_refusal,
    open_viewer,
    receive,
    selected_position,
)
from anatomocap.viewer.scene import MARKER_EDGES, PointSet, TrialScene, edge_indices
from anatomocap.viewer.server import (
    DEFAULT_METRES_PER_PX,
    LABEL_HALF_HEIGHT_PX,
    LABEL_HALF_WIDTH_PX,
    REFUSED_CLOSE_CODE,
    ClientView,
    ViewerDenied,
    check_origin,
    frustum_pose,
    label_heights_m,
    metres_per_px,
    nearest_to_ray,
    segments,
    session_cookie,
    subject_view,
    trial_id_from_path,
)
from tests.api.live_server import wait_for


def _user_id(reviewed, user_name: str) -> int:
    with reviewed.app.state.database.sessions() as db:
        return db.scalar(select(User.id).where(User.username == user_name))


def _near(position, expected_m) -> bool:
    return position is not None and np.allclose(position, expected_m, atol=1e-6)


def test_a_signed_in_browser_gets_the_trial_scene_and_the_page_drives_its_frame(reviewed):
    browser = reviewed.login(reviewed.admin, reviewed.password)
    viewer_page = browser.get(f"/trials/{reviewed.trial_id}/viewer")
    assert viewer_page.status_code == 200, viewer_page.text
    assert f"ws://127.0.0.1:{reviewed.viewer.port}/trials/{reviewed.trial_id}" in viewer_page.json()["url"]
    key = (_user_id(reviewed, reviewed.admin), reviewed.trial_id)
    state_url = f"/trials/{reviewed.trial_id}/viewer/state"
    assert browser.get(state_url).json() == {"open": False, "picks": 0, "selected": [], "frame": None}
    with open_viewer(reviewed.viewer.port, f"/trials/{reviewed.trial_id}", cookie_header(browser),
                     origin=f"http://127.0.0.1:{reviewed.viewer.port}") as websocket:
        views = wait_for(lambda: reviewed.viewer.views(key), 20, "the client's scene")
        scene = views[0].scene
        assert scene.markers.names == RRIS40_LABELS
        assert scene.joint_centres is not None and scene.joint_centres.names == JOINT_CENTRE_NAMES
        assert scene.ground_truth is not None, "the example trial has ground truth"
        assert len(scene.cameras) == 8 and scene.simulated
        markers = browser.get(f"/trials/{reviewed.trial_id}/markers", params={"format": "json"}).json()
        frame = 17
        expected_m = np.array([p if p is not None else [np.nan] * 3 for p in markers["positions_mm"][frame]]) / 1e3
        # The view reads the f32 document: float32 mm, within 1 µm of the JSON's.
        np.testing.assert_allclose(scene.markers.points_m[frame], expected_m, atol=1e-6)
        assert browser.get(state_url).json() == {"open": True, "picks": 0, "selected": [], "frame": 0}

        moved = browser.put(state_url, json={"frame": frame, "selected": ["RASIS", "NOT-A-MARKER"],
                                             "show_ground_truth": False})
        assert moved.status_code == 200, moved.text
        assert moved.json() == {"clients": 1}
        rasis_m = expected_m[RRIS40_LABELS.index("RASIS")]
        received = receive(websocket, lambda r: any(_near(selected_position(m, "RASIS"), rasis_m)
                                                    for _, m in r.messages), 10)
        assert any(_near(selected_position(m, "RASIS"), rasis_m) for _, m in received.messages), \
            "the viewer drew RASIS of frame 17 for the client"
        assert views[0].frame == frame and views[0].selected == ("RASIS",) and not views[0].show_ground_truth
        far = browser.put(state_url, json={"frame": 10_000})
        assert far.json() == {"clients": 1}
        wait_for(lambda: views[0].frame == scene.n_frames - 1, 10, "the last frame")

        assert browser.get(state_url).json() == {"open": True, "picks": 0, "selected": [], "frame": 10_000}
        lasis = scene.markers.points_m[views[0].frame, scene.markers.names.index("LASIS")]
        eye = lasis + np.array([2.0, -2.0, 1.0])
        click = _messages.SceneNodeClickMessage(
            name="/markers/pickable", instance_index=0, ray_origin=tuple(eye), ray_direction=tuple(lasis - eye),
            screen_pos=(0.5, 0.5), modifier=None, owner=str(views[0].client.client_id))
        websocket.send(msgspec.msgpack.encode(click.as_serializable_dict()))
        picked = wait_for(lambda: (s := browser.get(state_url).json())["picks"] == 1 and s, 10, "the click")
        assert picked == {"open": True, "picks": 1, "selected": ["LASIS"], "frame": 10_000}
        assert views[0].selected == ("LASIS",)
    wait_for(lambda: not reviewed.viewer.views(key), 10, "the client to go")
    closed = wait_for(lambda: not (s := browser.get(state_url).json())["open"] and s, 10, "the view closed")
    assert closed == {"open": False, "picks": 1, "selected": ["LASIS"], "frame": 10_000}


def test_the_viewer_refuses_clients_the_api_would_refuse(reviewed):
    """Finding 11 of issue 16 and finding 5 of issue 34, with the ``websockets`` library: each client the API
    would refuse is refused in the websocket's opening handshake (403, 404 for a trial it may not see) with the
    reason, so it never gets a websocket (nor anything of the trial)."""
    database, passwords = reviewed.app.state.database, reviewed.app.state.passwords
    admin = reviewed.login(reviewed.admin, reviewed.password)
    expiring = reviewed.login(reviewed.admin, reviewed.password)
    with database.sessions() as db:
        newest = db.scalars(select(BrowserSession).order_by(BrowserSession.id.desc())).first()
        newest.expires_at = utcnow() - timedelta(seconds=1)
        db.commit()
        other_lab = labs.create_lab(db, None, "another lab")
        users.create_user(db, passwords, None, username="outsider", password="correct horse battery",
                          role=Role.clinician, lab_id=other_lab.id)
    outsider = reviewed.login("outsider", "correct horse battery")
    trial = f"/trials/{reviewed.trial_id}"
    own_origin = f"http://127.0.0.1:{reviewed.viewer.port}"
    cases = {
        "no cookie": (trial, None, own_origin, 403, "not logged in"),
        "forged cookie": (trial, "anatomocap_session=forged.signature", own_origin, 403, "not valid"),
        "expired cookie": (trial, cookie_header(expiring), own_origin, 403, "expired"),
        "another lab's user": (trial, cookie_header(outsider), own_origin, 404, "not found"),
        "foreign origin": (trial, cookie_header(admin), "http://evil.example", 403, "may not open this viewer"),
        "malformed path": ("/etc/passwd", cookie_header(admin), own_origin, 403, "must end in /trials/ID"),
        "traversing path": (f"{trial}/../1", cookie_header(admin), own_origin, 403, "must end in /trials/ID"),
        "unknown trial": ("/trials/999999", cookie_header(admin), own_origin, 404, "not found"),
    }
    for case, (path, cookie, origin, status, reason) in cases.items():
        refused = handshake_refusal(reviewed.viewer.port, path, cookie, origin)
        assert refused is not None, f"{case}: the websocket opened"
        assert refused[0] == status and reason in refused[1], f"{case}: {refused}"
    assert outsider.get(f"/trials/{reviewed.trial_id}/viewer").status_code == 404
    assert not reviewed.viewer.views((_user_id(reviewed, "outsider"), reviewed.trial_id))
    assert not reviewed.viewer.views((_user_id(reviewed, reviewed.admin), reviewed.trial_id))


def test_a_session_ended_after_the_handshake_is_refused_when_the_client_connects(reviewed):
    """The check runs again when viser counts the client as connected (its first camera message): a session
    ended after the handshake has its websocket closed with 1008 and the reason, and nothing of the trial."""
    browser = reviewed.login(reviewed.admin, reviewed.password)
    cookie = cookie_header(browser)
    websocket = connect(f"ws://127.0.0.1:{reviewed.viewer.port}/trials/{reviewed.trial_id}",
                        subprotocols=[PROTOCOL], additional_headers={"Cookie": cookie}, open_timeout=20)
    with websocket:
        assert browser.post("/auth/logout").status_code == 204
        pose = _messages.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(3.0, -3.0, 2.0), fov=1.0,
                                             near=0.01, far=100.0, image_height=600, image_width=800,
                                             look_at=(0.0, 0.0, 1.0), up_direction=(0.0, 0.0, 1.0))
        websocket.send(msgspec.msgpack.encode(pose.as_serializable_dict()))
        received = receive(websocket, lambda r: False, 20)
    assert received.close_code == REFUSED_CLOSE_CODE and "not valid" in received.close_reason, received
    shown = {n for n in received.names() if n.startswith(("/markers", "/joint_centres", "/cameras",
                                                          "/ground_truth", "/selected"))}
    assert not shown, f"the refused client was sent {sorted(shown)}"


def test_viewer_routes_need_a_viewer_and_a_credential(reviewed):
    anonymous = reviewed.login(reviewed.admin, reviewed.password)
    anonymous.cookies.clear()
    assert anonymous.get(f"/trials/{reviewed.trial_id}/viewer").status_code == 401
    assert anonymous.put(f"/trials/{reviewed.trial_id}/viewer/state", json={"frame": 1}).status_code == 401
    settings = reviewed.app.state.settings
    reviewed.app.state.settings = settings.model_copy(update={"viewer_port": None})
    try:
        browser = reviewed.login(reviewed.admin, reviewed.password)
        response = browser.get(f"/trials/{reviewed.trial_id}/viewer")
        assert response.status_code == 503 and response.json()["type"] == "viewer-unavailable"
    finally:
        reviewed.app.state.settings = settings


def test_a_view_adopts_only_a_newer_stored_state():
    """Regression: the follower read the state, then the view's own click stored a newer one; the stale read
    must not undo the click's selection."""
    names = ("RASIS", "LASIS")
    markers = PointSet(names, np.zeros((10, 2, 3)), np.zeros((0, 2), dtype=int))
    scene = TrialScene(trial_id=1, frame_rate=50.0, markers=markers, joint_centres=None, ground_truth=None,
                       cameras=(), simulated=True)
    view = ClientView(client=None, key=(1, 1), scene=scene)
    assert view.adopt(ViewerState(frame=99, selected=["LASIS", "NOPE"], show_ground_truth=False, version=3))
    assert (view.frame, view.selected, view.show_ground_truth, view.version) == (9, ("LASIS",), False, 3)
    view.selected, view.version = ("LASIS", "RASIS"), 4  # a click, stored as version 4
    assert not view.adopt(ViewerState(frame=2, selected=[], show_ground_truth=True, version=3))
    assert not view.adopt(ViewerState(frame=2, selected=[], show_ground_truth=True, version=4))
    assert (view.frame, view.selected) == (9, ("LASIS", "RASIS"))
    assert view.adopt(ViewerState(frame=2, selected=["RASIS"], show_ground_truth=True, version=5))
    assert (view.frame, view.selected, view.version) == (2, ("RASIS",), 5)


def test_addresses_and_cookies_are_parsed_strictly():
    assert trial_id_from_path("/trials/12") == 12
    assert trial_id_from_path("/trials/12/?x=1") == 12
    for path in ("/trials/abc", "/trials/1/../2", "/", "/trials/"):
        with pytest.raises(ViewerDenied):
            trial_id_from_path(path)
    assert session_cookie("a=1; anatomocap_session=abc.def", "anatomocap_session") == "abc.def"
    with pytest.raises(ViewerDenied, match="not logged in"):
        session_cookie("a=1", "anatomocap_session")
    check_origin("http://lab.example:8000", "lab.example:8001")
    check_origin(None, "lab.example:8001")
    with pytest.raises(ViewerDenied, match="may not open"):
        check_origin("http://lab.example.evil.test", "lab.example:8001")


def test_a_frustum_looks_where_the_camera_projects_its_principal_point():
    camera = Camera("c", (1920, 1200), np.array([[1500.0, 0, 950], [0, 1500, 610], [0, 0, 1]]), np.zeros(5),
                    np.array([0.3, -1.2, 0.4]), np.array([0.5, 0.2, 4.0]))
    wxyz, position = frustum_pose(camera)
    world_from_cam = viser.transforms.SO3(wxyz).as_matrix()
    ahead = position + 3.0 * world_from_cam[:, 2]
    np.testing.assert_allclose(camera.project(ahead[None])[0], [950, 610], atol=1e-6)
    np.testing.assert_allclose(position, camera.center_world)


def test_bones_skip_missing_markers():
    names = ("RASIS", "LASIS", "RFLE")
    edges = edge_indices(names, MARKER_EDGES)
    assert sorted(map(tuple, edges.tolist())) == [(0, 1), (0, 2)]
    points = np.array([[0.0, 0, 0], [1, 0, 0], [np.nan, np.nan, np.nan]])
    np.testing.assert_array_equal(segments(points, edges), [[[0, 0, 0], [1, 0, 0]]])


def test_a_click_picks_the_marker_nearest_to_its_ray():
    points = np.array([[0.0, 0, 0], [1, 0, 0], [np.nan] * 3, [0, 0, -5]])
    assert nearest_to_ray(points, np.array([1.0, 0, 5]), np.array([0.0, 0.01, -1])) == 1
    assert nearest_to_ray(points, np.array([0.0, 0, 5]), np.array([0.0, 0, -1])) == 0
    assert nearest_to_ray(points, np.array([0.0, 0, -6]), np.array([0.0, 0, -1])) is None, "all behind the eye"
    assert nearest_to_ray(points, np.array([3.0, 3, 5]), np.array([0.0, 0, -1])) is None, "too far from any"


def test_the_view_frames_the_subject_from_between_the_cameras():
    rng = np.random.default_rng(0)
    walk = rng.normal([1.0, 0.5, 1.0], [1.5, 0.2, 0.4], (2000, 3))
    cameras = np.array([[5.0, 0.5, 1.7], [1.0, 4.5, 1.7], [-3.0, 0.5, 1.7], [1.0, -3.5, 1.7]])
    look_at, position = subject_view(walk, cameras)
    np.testing.assert_allclose(look_at, [1.0, 0.5, 1.0], atol=0.1)
    eye = np.degrees(np.arctan2(position[1] - look_at[1], position[0] - look_at[0]))
    nearest = min(abs((eye - np.degrees(np.arctan2(c[1] - 0.5, c[0] - 1.0)) + 180) % 360 - 180) for c in cameras)
    assert nearest >= 40  # no camera frustum between the eye and the subject
    distance = np.linalg.norm(position - look_at)
    low, high = np.percentile(walk, [1, 99], axis=0)
    walked = (high - low)[:2].max()
    assert 1.6 * (high - low)[2] <= distance < 1.2 * walked  # most of the walk in view, the subject not a speck
    assert position[2] > look_at[2]


def test_labels_of_markers_close_together_take_heights_that_clear_each_other():
    """Issue 30: the labels of LPSIS and RPSIS (0.09 m apart) touched at frame 60, and all four pelvis labels
    when the subject had walked away (a label keeps its size on the screen, so it grows in the world)."""
    pelvis_m = {"RASIS": (0.12, 0.10, 1.00), "LASIS": (0.12, -0.10, 1.00), "RTEMP": (0.0, 0.08, 1.62),
                "RPSIS": (-0.06, 0.045, 1.03), "C7": (-0.05, 0.0, 1.45), "RHEE": (-0.1, 0.1, 0.05),
                "LPSIS": (-0.06, -0.045, 1.03), "LHEE": (-0.1, -0.1, 0.05)}
    names = list(pelvis_m)
    points_m = np.array(list(pelvis_m.values()))
    for pixel_m in (DEFAULT_METRES_PER_PX, 2.5 * DEFAULT_METRES_PER_PX):
        heights_m = label_heights_m(points_m, pixel_m)
        anchors_m = points_m + np.outer(heights_m, (0.0, 0.0, 1.0))
        for i in range(len(anchors_m)):
            for j in range(i + 1, len(anchors_m)):
                across_px = np.hypot(*(anchors_m[i, :2] - anchors_m[j, :2])) / pixel_m
                up_px = abs(anchors_m[i, 2] - anchors_m[j, 2]) / pixel_m
                assert across_px >= 2 * LABEL_HALF_WIDTH_PX or up_px >= 2 * LABEL_HALF_HEIGHT_PX, \
                    (names[i], names[j], across_px, up_px)
        assert heights_m[names.index("LPSIS")] != heights_m[names.index("RPSIS")]
        assert heights_m[names.index("LHEE")] != heights_m[names.index("RHEE")]  # the two heels ("LFALRFAL")
        # A marker far from the others keeps its label low, next to it.
        assert heights_m[names.index("RHEE")] == 0.06
    near, far = (label_heights_m(points_m, pixel_m) for pixel_m in (DEFAULT_METRES_PER_PX, 2.5 * DEFAULT_METRES_PER_PX))
    assert near[names.index("RTEMP")] == 0.06 and far[names.index("LPSIS")] > near[names.index("LPSIS")]
    assert label_heights_m(np.empty((0, 3))).shape == (0,)


def test_a_pixel_of_the_view_at_the_markers():
    """Hand calculation: 2 m away, 60° vertical field of view, 500 rows: 2 · 2 · tan 30° / 500 m a pixel."""
    points_m = np.array([[2.0, 0.0, 1.0], [0.0, 2.0, 1.0]])
    assert metres_per_px(np.array([0.0, 0.0, 1.0]), points_m, np.deg2rad(60.0), 500) == \
        pytest.approx(4 * np.tan(np.deg2rad(30.0)) / 500)
