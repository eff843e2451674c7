"""The review viewer against a real API and viser server: the same session-cookie check as the API, lab
scoping, the trial's scene read through the services, and the review page driving its frame."""

from __future__ import annotations

import logging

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
from anatomocap.db.enums import Role
from anatomocap.db.models import BrowserSession
from anatomocap.services import labs, users
from anatomocap.viewer.scene import MARKER_EDGES, edge_indices
from anatomocap.viewer.server import (
    ViewerDenied,
    check_origin,
    frustum_pose,
    nearest_to_ray,
    segments,
    session_cookie,
    subject_view,
    trial_id_from_path,
)
from tests.api.live_server import wait_for

PROTOCOL = f"viser-v{viser.__version__}"


def _ws_url(reviewed, path: str) -> str:
    return f"ws://127.0.0.1:{reviewed.viewer.port}{path}"


def _open_viewer(reviewed, path: str, cookie: str | None, origin: str | None = None):
    """A websocket client as the viser page is one: viser counts a client as connected once it has sent its
    first camera pose."""
    websocket = connect(_ws_url(reviewed, path), subprotocols=[PROTOCOL], origin=origin,
                        additional_headers={"Cookie": cookie} if cookie else {})
    pose = _messages.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(3.0, -3.0, 2.0), fov=1.0, near=0.01,
                                         far=100.0, image_height=600, image_width=800, look_at=(0.0, 0.0, 1.0),
                                         up_direction=(0.0, 0.0, 1.0))
    websocket.send(msgspec.msgpack.encode(pose.as_serializable_dict()))
    return websocket


def _browser_session_id(reviewed, user_name: str) -> int:
    with reviewed.app.state.database.sessions() as db:
        sessions = db.scalars(select(BrowserSession).join(BrowserSession.user)
                              .where(BrowserSession.user.has(username=user_name))).all()
        assert len(sessions) == 1
        return sessions[0].id


def test_a_signed_in_browser_gets_the_trial_scene_and_the_page_drives_its_frame(reviewed):
    browser = reviewed.login(reviewed.admin, reviewed.password)
    viewer_page = browser.get(f"/trials/{reviewed.trial_id}/viewer")
    assert viewer_page.status_code == 200, viewer_page.text
    assert f"ws://127.0.0.1:{reviewed.viewer.port}/trials/{reviewed.trial_id}" in viewer_page.json()["url"]
    session_id = _browser_session_id(reviewed, reviewed.admin)
    cookie = "; ".join(f"{k}={v}" for k, v in browser.cookies.items())
    with _open_viewer(reviewed, f"/trials/{reviewed.trial_id}", cookie,
                      origin=f"http://127.0.0.1:{reviewed.viewer.port}") as websocket:
        views = wait_for(lambda: reviewed.viewer.clients(session_id, reviewed.trial_id), 20, "the client's scene")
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

        moved = browser.put(f"/trials/{reviewed.trial_id}/viewer/state",
                            json={"frame": frame, "selected": ["RASIS", "NOT-A-MARKER"], "show_ground_truth": False})
        assert moved.status_code == 200, moved.text
        assert moved.json() == {"clients": 1}
        assert views[0].frame == frame and views[0].selected == ("RASIS",) and not views[0].show_ground_truth
        far = browser.put(f"/trials/{reviewed.trial_id}/viewer/state", json={"frame": 10_000})
        assert far.json() == {"clients": 1} and views[0].frame == scene.n_frames - 1

        assert browser.get(f"/trials/{reviewed.trial_id}/viewer/state").json() == {
            "open": True, "picks": 0, "selected": [], "frame": scene.n_frames - 1}
        lasis = scene.markers.points_m[views[0].frame, scene.markers.names.index("LASIS")]
        eye = lasis + np.array([2.0, -2.0, 1.0])
        click = _messages.SceneNodeClickMessage(
            name="/markers/pickable", instance_index=0, ray_origin=tuple(eye), ray_direction=tuple(lasis - eye),
            screen_pos=(0.5, 0.5), modifier=None, owner=str(views[0].client.client_id))
        websocket.send(msgspec.msgpack.encode(click.as_serializable_dict()))
        wait_for(lambda: views[0].picks == 1, 10, "the click")
        assert browser.get(f"/trials/{reviewed.trial_id}/viewer/state").json() == {
            "open": True, "picks": 1, "selected": ["LASIS"], "frame": scene.n_frames - 1}
    wait_for(lambda: not reviewed.viewer.clients(session_id, reviewed.trial_id), 10, "the client to go")


def _refused(reviewed, caplog, path: str, cookie: str | None, origin: str | None = None) -> str:
    caplog.clear()
    with _open_viewer(reviewed, path, cookie, origin):
        wait_for(lambda: "refused" in caplog.text, 20, "the refusal")
    return caplog.text


def test_the_viewer_refuses_clients_the_api_would_refuse(reviewed, caplog):
    caplog.set_level(logging.INFO, logger="anatomocap.viewer.server")
    assert "not logged in" in _refused(reviewed, caplog, f"/trials/{reviewed.trial_id}", None)
    assert "not valid" in _refused(reviewed, caplog, f"/trials/{reviewed.trial_id}",
                                   "anatomocap_session=forged.signature")
    admin = reviewed.login(reviewed.admin, reviewed.password)
    admin_cookie = "; ".join(f"{k}={v}" for k, v in admin.cookies.items())
    assert "must end in /trials/ID" in _refused(reviewed, caplog, "/etc/passwd", admin_cookie)
    assert "not found" in _refused(reviewed, caplog, "/trials/999999", admin_cookie)
    assert "may not open this viewer" in _refused(reviewed, caplog, f"/trials/{reviewed.trial_id}", admin_cookie,
                                                  origin="http://evil.example")

    database, passwords = reviewed.app.state.database, reviewed.app.state.passwords
    with database.sessions() as db:
        other_lab = labs.create_lab(db, None, "another lab")
        users.create_user(db, passwords, None, username="outsider", password="correct horse battery",
                          role=Role.clinician, lab_id=other_lab.id)
    outsider = reviewed.login("outsider", "correct horse battery")
    outsider_cookie = "; ".join(f"{k}={v}" for k, v in outsider.cookies.items())
    assert "not found" in _refused(reviewed, caplog, f"/trials/{reviewed.trial_id}", outsider_cookie)
    assert outsider.get(f"/trials/{reviewed.trial_id}/viewer").status_code == 404
    assert not reviewed.viewer.clients(_browser_session_id(reviewed, "outsider"), reviewed.trial_id)


def test_viewer_routes_need_a_viewer_and_a_credential(reviewed):
    anonymous = reviewed.login(reviewed.admin, reviewed.password)
    anonymous.cookies.clear()
    assert anonymous.get(f"/trials/{reviewed.trial_id}/viewer").status_code == 401
    reviewed.app.state.viewer = None
    try:
        browser = reviewed.login(reviewed.admin, reviewed.password)
        response = browser.get(f"/trials/{reviewed.trial_id}/viewer")
        assert response.status_code == 503 and response.json()["type"] == "viewer-unavailable"
    finally:
        reviewed.app.state.viewer = reviewed.viewer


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
    assert 2.2 * (high - low)[2] <= distance < 1.2 * walked  # most of the walk in view, the subject not a speck
    assert position[2] > look_at[2]
