"""Whole-file uploads of a trial's inputs: detections (.npz), ground truth (TRC, C3D), videos. Validation
with the pipeline's readers, checksums, limits, media types, path tricks, lab scoping — and nothing stored
when anything is wrong."""

from __future__ import annotations

import hashlib
import io
import zipfile
from datetime import timedelta

import numpy as np
from sqlalchemy import select, update

from anatomocap.core.detections import Detections
from anatomocap.core.trajectories import Trajectories
from anatomocap.db.base import utcnow
from anatomocap.db.models import ApiToken, Artifact, Video
from anatomocap.io.c3d import write_c3d
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.io.trc import read_trc, trc_text
from tests.api.conftest import assert_problem
from tests.api.trial_files import make_trial, put_file, video_bytes


def stored_files(storage) -> list[str]:
    """Every file in storage, relative to its root; the temporary folder must be empty."""
    temporary = [p for p in (storage.root / ".tmp").rglob("*") if p.is_file()]
    assert temporary == [], temporary
    return sorted(
        str(p.relative_to(storage.root))
        for p in storage.root.rglob("*")
        if p.is_file() and ".tmp" not in p.parts
    )


def artifacts(app, trial_id: int) -> list[Artifact]:
    with app.state.database.sessions() as db:
        return list(db.scalars(select(Artifact).where(Artifact.trial_id == trial_id).order_by(Artifact.id)))


def test_detections_are_validated_checksummed_and_stored(world, app, scene, storage):
    trial = make_trial(world, scene)
    data = scene.files.detections.read_bytes()
    response = put_file(world, "manager_a", trial["id"], "detections", data, "application/octet-stream")
    assert response.status_code == 200, response.text
    stored = response.json()
    expected = read_detections(scene.files.detections)
    assert stored["checksum"] == hashlib.sha256(data).hexdigest() and stored["size_bytes"] == len(data)
    assert stored["meta"]["cameras"] == scene.camera_names
    assert stored["meta"]["n_frames"] == expected.n_frames and stored["meta"]["simulated"] is True
    [artifact] = artifacts(app, trial["id"])
    assert artifact.path.startswith(f"trials/{trial['id']}/inputs/") and artifact.path.endswith(".npz")
    assert storage.local_path(artifact.path).read_bytes() == data
    after = world.call("manager_a", "GET", f"/trials/{trial['id']}").json()
    assert after["status"] == "ready" and after["frame_rate"] == expected.frame_rate
    inputs = world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()
    assert inputs["detections"] == stored and inputs["ground_truth"] is None and inputs["videos"] == []

    again = put_file(world, "manager_a", trial["id"], "detections", data, "application/x-npz")
    assert again.status_code == 200 and again.json()["checksum"] == stored["checksum"]
    assert [a.kind for a in artifacts(app, trial["id"])] == ["detections"]
    assert stored_files(storage) == [artifacts(app, trial["id"])[0].path]


def _npz_without_keypoints() -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, camera_names=np.array(["a", "b"]), keypoint_names=np.array(["K"]), frame_rate=50.0)
    return buffer.getvalue()


def test_bad_detections_are_clear_problems_and_store_nothing(world, app, scene, storage, tmp_path):
    trial = make_trial(world, scene)
    good = read_detections(scene.files.detections)
    renamed = Detections(
        good.keypoints, ("cam01", "cam02", "elsewhere", "cam04"), good.keypoint_names, good.frame_rate
    )
    write_detections(renamed, tmp_path / "renamed.npz")
    zip_bytes = io.BytesIO()
    with zipfile.ZipFile(zip_bytes, "w") as archive:
        archive.writestr("keypoints.npy", b"\x93NUMPY garbage")
    cases = [
        (b"this is not an npz file", "not a readable detections"),
        (zip_bytes.getvalue(), "detections.npz"),
        (_npz_without_keypoints(), "missing arrays ['keypoints']"),
        ((tmp_path / "renamed.npz").read_bytes(), "elsewhere"),
    ]
    for data, fragment in cases:
        response = put_file(world, "manager_a", trial["id"], "detections", data, "application/octet-stream")
        problem = assert_problem(response, 422, "invalid-detections")
        assert fragment in problem["detail"]
        assert str(storage.root) not in response.text and ".tmp" not in response.text
    for content_type in ("application/json", "text/plain", "multipart/form-data; boundary=x", ""):
        response = put_file(
            world, "manager_a", trial["id"], "detections", scene.files.detections.read_bytes(), content_type
        )
        problem = assert_problem(response, 415, "unsupported-media-type")
        assert "application/octet-stream" in problem["accepted"]
    assert artifacts(app, trial["id"]) == [] and stored_files(storage) == []
    assert world.call("manager_a", "GET", f"/trials/{trial['id']}").json()["status"] == "created"


def test_size_limits_hold_while_streaming(world, app, scene, storage):
    trial = make_trial(world, scene)
    data = scene.files.detections.read_bytes()
    app.state.settings = app.state.settings.model_copy(update={"max_detections_bytes": len(data) - 1})
    declared = put_file(world, "manager_a", trial["id"], "detections", data, "application/octet-stream")
    assert assert_problem(declared, 413, "content-too-large")["limit_bytes"] == len(data) - 1

    def chunks():
        for start in range(0, len(data), 65536):
            yield data[start : start + 65536]

    streamed = world.call(
        "manager_a",
        "PUT",
        f"/trials/{trial['id']}/detections",
        content=chunks(),
        headers={"Content-Type": "application/octet-stream"},
    )
    assert "content-length" not in streamed.request.headers
    assert_problem(streamed, 413, "content-too-large")
    assert artifacts(app, trial["id"]) == [] and stored_files(storage) == []
    app.state.settings = app.state.settings.model_copy(update={"max_detections_bytes": len(data)})
    accepted = world.call(
        "manager_a",
        "PUT",
        f"/trials/{trial['id']}/detections",
        content=chunks(),
        headers={"Content-Type": "application/octet-stream"},
    )
    assert accepted.status_code == 200, accepted.text
    assert accepted.json()["checksum"] == hashlib.sha256(data).hexdigest()


def test_ground_truth_formats_name_maps_and_bad_files(world, app, scene, storage, tmp_path, shared_data):
    trial = make_trial(world, scene)
    truth = read_trc(scene.files.ground_truth)
    response = put_file(
        world,
        "manager_a",
        trial["id"],
        "ground-truth",
        scene.files.ground_truth.read_bytes(),
        "text/plain",
        format="trc",
    )
    assert response.status_code == 200, response.text
    meta = response.json()["meta"]
    assert meta["format"] == "trc" and meta["marker_set"] == "rris" and meta["markers"] == list(truth.names)
    assert meta["n_frames"] == truth.n_frames and meta["unmapped_labels"] == [] and meta["label_swaps"] == []
    # A real recording whose mocap labelling exchanged the right knee's epicondyles: repaired, and said so.
    swapped = put_file(world, "manager_a", trial["id"], "ground-truth",
                       (shared_data / "mocap" / "biobuddy-right-hip.c3d").read_bytes(), "application/octet-stream",
                       format="c3d")
    assert swapped.status_code == 200, swapped.text
    assert swapped.json()["meta"]["label_swaps"] == ["RFLE and RFME exchanged in frames 732–1689"]

    write_c3d(truth, tmp_path / "truth.c3d")
    c3d = (tmp_path / "truth.c3d").read_bytes()
    # The format from the file name's suffix only; the path in it is ignored.
    response = world.call(
        "manager_a",
        "PUT",
        f"/trials/{trial['id']}/ground-truth",
        content=c3d,
        headers={
            "Content-Type": "application/octet-stream",
            "Content-Disposition": 'attachment; filename="../../../etc/passwd.c3d"',
        },
    )
    assert response.status_code == 200, response.text
    assert response.json()["meta"]["format"] == "c3d" and len(response.json()["meta"]["markers"]) == 40
    [upload] = [a for a in artifacts(app, trial["id"]) if a.kind == "ground_truth"]
    assert upload.path.startswith(f"trials/{trial['id']}/inputs/") and upload.path.endswith(".c3d")
    assert upload.checksum == hashlib.sha256(c3d).hexdigest()
    assert not (storage.root.parent / "etc").exists()

    unknown = Trajectories(truth.points, tuple(f"X{k}" for k in range(len(truth.names))), truth.frame_rate)
    cases = [
        (trc_text(unknown).encode(), "trc", 422, "unknown-markers"),
        (c3d[: len(c3d) // 3], "c3d", 422, "invalid-trajectories"),
        (b"\x00\x01 garbage", "c3d", 422, "invalid-trajectories"),
        (b"PathFileType\t4\n", "trc", 422, "invalid-trajectories"),
        (c3d, "xyz", 422, "unsupported-format"),
    ]
    for data, fmt, status, problem_type in cases:
        response = put_file(
            world, "manager_a", trial["id"], "ground-truth", data, "application/octet-stream", format=fmt
        )
        problem = assert_problem(response, status, problem_type)
        assert str(storage.root) not in response.text
    assert "X0" in problem["detail"] or problem_type != "unknown-markers"
    assert_problem(
        put_file(world, "manager_a", trial["id"], "ground-truth", c3d, "application/octet-stream"),
        422,
        "format-required",
    )
    assert_problem(
        put_file(world, "manager_a", trial["id"], "ground-truth", c3d, "image/png", format="c3d"),
        415,
        "unsupported-media-type",
    )
    assert_problem(
        put_file(
            world,
            "manager_a",
            trial["id"],
            "ground-truth",
            c3d,
            "application/octet-stream",
            format="c3d",
            marker_set="no-such-map",
        ),
        422,
        "unknown-markers",
    )
    assert [a.path for a in artifacts(app, trial["id"])] == [upload.path]
    assert stored_files(storage) == [upload.path]


def test_whole_videos_per_calibration_camera(world, app, scene, storage):
    trial = make_trial(world, scene)
    first = video_bytes()
    response = put_file(world, "clinician_a", trial["id"], "videos/cam02", first, "video/mp4")
    assert response.status_code == 200, response.text
    assert response.json()["camera"] == "cam02"
    assert response.json()["checksum"] == hashlib.sha256(first).hexdigest()
    second = video_bytes(seed=1)
    response = put_file(world, "clinician_a", trial["id"], "videos/cam02", second, "application/octet-stream")
    assert response.status_code == 200 and response.json()["size_bytes"] == len(second)
    with app.state.database.sessions() as db:
        [video] = db.scalars(select(Video).where(Video.trial_id == trial["id"])).all()
    assert video.path.startswith(f"trials/{trial['id']}/videos/") and video.path.endswith(".bin")
    assert stored_files(storage) == [video.path] and storage.local_path(video.path).read_bytes() == second

    for camera in ("cam99", "CAM02", "cam02.", "%2E%2E", "cam02%00", "..%5Ccam02"):
        response = put_file(world, "clinician_a", trial["id"], f"videos/{camera}", first, "video/mp4")
        problem = assert_problem(response, 422, "unknown-camera")
        assert problem["cameras"] == scene.camera_names
    for path in ("videos/..%2F..%2Fcam02", "videos/%2Fetc%2Fpasswd", "videos/..", "videos/cam02/../../1"):
        response = put_file(world, "clinician_a", trial["id"], path, first, "video/mp4")
        assert response.status_code in (404, 405, 422), response.text
        assert response.headers["content-type"].startswith("application/problem+json")
    assert_problem(
        put_file(world, "clinician_a", trial["id"], "videos/cam01", first, "text/plain"),
        415,
        "unsupported-media-type",
    )
    assert_problem(
        put_file(world, "clinician_a", trial["id"], "videos/cam01", b"", "video/mp4"), 422, "empty-body"
    )
    assert stored_files(storage) == [video.path]
    inputs = world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()
    assert [(v["camera"], v["size_bytes"]) for v in inputs["videos"]] == [("cam02", len(second))]


def test_another_labs_trial_and_unknown_ids_are_not_found(world, app, scene, storage):
    trial = make_trial(world, scene)
    data = scene.files.detections.read_bytes()
    for user, trial_id in (
        ("clinician_b", trial["id"]),
        ("manager_b", trial["id"]),
        ("clinician_a", 999_999),
    ):
        for what, content_type in (
            ("detections", "application/octet-stream"),
            ("ground-truth", "text/plain"),
            ("videos/cam01", "video/mp4"),
        ):
            response = put_file(world, user, trial_id, what, data, content_type, format="trc")
            problem = assert_problem(response, 404, "not-found")
            assert problem["resource"] == "trial" and "another lab" not in problem["detail"]
        assert_problem(world.call(user, "GET", f"/trials/{trial_id}/inputs"), 404, "not-found")
        assert_problem(
            world.call(user, "POST", f"/trials/{trial_id}/videos/cam01/uploads", json={"size_bytes": 10}),
            404,
            "not-found",
        )
    assert artifacts(app, trial["id"]) == [] and stored_files(storage) == []


def test_expired_and_missing_tokens_store_nothing(world, app, scene, storage):
    trial = make_trial(world, scene)
    data = scene.files.detections.read_bytes()
    response = world.client.put(
        f"/api/v1/trials/{trial['id']}/detections",
        content=data,
        headers={"Content-Type": "application/octet-stream"},
    )
    assert_problem(response, 401, "not-authenticated")
    headers = world.headers("clinician_a")
    with app.state.database.sessions() as db:
        db.execute(update(ApiToken).values(expires_at=utcnow() - timedelta(seconds=1)))
        db.commit()
    response = world.client.put(
        f"/api/v1/trials/{trial['id']}/detections",
        content=data,
        headers={**headers, "Content-Type": "application/octet-stream"},
    )
    assert_problem(response, 401, "token-expired")
    assert artifacts(app, trial["id"]) == [] and stored_files(storage) == []


def test_videos_are_probed_when_stored_and_refused_naming_the_camera(world, app, scene, storage):
    trial = make_trial(world, scene)
    text = b"these are my notes, not a video\n" * 10
    problem = assert_problem(put_file(world, "clinician_a", trial["id"], "videos/cam01", text, "video/mp4"),
                             422, "invalid-video")
    assert "the video of camera cam01" in problem["detail"] and "not a readable video" in problem["detail"]
    assert ".mp4" not in problem["detail"] and "inputs" not in problem["detail"]
    small = video_bytes((640, 480))
    problem = assert_problem(put_file(world, "clinician_a", trial["id"], "videos/cam02", small, "video/mp4"),
                             422, "invalid-video")
    assert problem["camera"] == "cam02" and problem["video_size_px"] == [640, 480]
    assert "calibrated at 1920×1200" in problem["detail"]
    # A resumable upload of a file that is no video is refused when it completes, and closed.
    upload = world.call("clinician_a", "POST", f"/trials/{trial['id']}/videos/cam03/uploads",
                        json={"size_bytes": len(text), "sha256": hashlib.sha256(text).hexdigest()}).json()
    path = f"/trials/{trial['id']}/videos/cam03/uploads/{upload['id']}"
    assert world.call("clinician_a", "PATCH", path, content=text,
                      headers={"Content-Type": "application/octet-stream", "Upload-Offset": "0"}).status_code == 200
    problem = assert_problem(world.call("clinician_a", "POST", f"{path}/complete", json={}), 422, "invalid-video")
    assert "the video of camera cam03" in problem["detail"]
    assert world.call("clinician_a", "GET", path).json()["status"] == "aborted"
    assert stored_files(storage) == []
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "created"

    # Every camera's video must hold the same frames: a camera with another frame count is refused, naming both.
    names = scene.camera_names

    def put_video(camera: str, data: bytes):
        return put_file(world, "clinician_a", trial["id"], f"videos/{camera}", data, "video/mp4")

    assert put_video(names[0], video_bytes()).status_code == 200
    problem = assert_problem(put_video(names[1], video_bytes(frames=4)), 422, "invalid-video")
    assert problem["frame_counts"] == {names[1]: 4, names[0]: 3} and names[0] in problem["detail"]
    # The trial is ready only once every camera of its calibration has a usable video.
    for name in names[1:-1]:
        assert put_video(name, video_bytes()).status_code == 200
        assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "created"
    assert put_video(names[-1], video_bytes()).status_code == 200
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "ready"
