"""Resumable chunked upload of large videos: offsets, ranges, checksums, limits, expiry."""

from __future__ import annotations

import hashlib
from datetime import timedelta

from sqlalchemy import select, update

from anatomocap.db.base import utcnow
from anatomocap.db.enums import UploadStatus
from anatomocap.db.models import Upload, Video
from anatomocap.services import sweeps
from tests.api.conftest import assert_problem
from tests.api.test_uploads import stored_files
from tests.api.trial_files import make_trial, video_bytes

VIDEO = video_bytes()


def _open(world, trial_id, camera="cam01", data=VIDEO, sha256=True, user="clinician_a"):
    body = {"size_bytes": len(data), "content_type": "video/mp4"}
    if sha256:
        body["sha256"] = hashlib.sha256(data).hexdigest()
    return world.call(user, "POST", f"/trials/{trial_id}/videos/{camera}/uploads", json=body)


def _chunk(world, path, data, start, headers=None, user="clinician_a"):
    headers = headers or {"Content-Range": f"bytes {start}-{start + len(data) - 1}/{len(VIDEO)}"}
    return world.call(
        user, "PATCH", path, content=data, headers={"Content-Type": "application/octet-stream", **headers}
    )


def test_upload_in_chunks_resumes_from_the_committed_offset(world, app, scene, storage):
    trial = make_trial(world, scene)
    opened = _open(world, trial["id"])
    assert opened.status_code == 201, opened.text
    upload = opened.json()
    assert upload["offset"] == 0 and upload["status"] == "open" and upload["size_bytes"] == len(VIDEO)
    path = f"/trials/{trial['id']}/videos/cam01/uploads/{upload['id']}"
    assert opened.headers["location"].endswith(f"/api/v1{path}")

    first = _chunk(world, path, VIDEO[:100_000], 0)
    assert first.status_code == 200, first.text
    assert first.json()["offset"] == 100_000 and first.headers["upload-offset"] == "100000"
    head = world.call("clinician_a", "HEAD", path)
    assert head.status_code == 200 and head.headers["upload-offset"] == "100000"
    assert head.headers["upload-length"] == str(len(VIDEO)) and head.content == b""

    repeated = _chunk(world, path, VIDEO[:100_000], 0)
    assert assert_problem(repeated, 409, "offset-mismatch")["offset"] == 100_000
    assert_problem(
        _chunk(
            world,
            path,
            VIDEO[100_000:],
            100_000,
            {"Content-Range": f"bytes 100000-{len(VIDEO)}/{len(VIDEO)}"},
        ),
        400,
        "bad-range",
    )
    too_long = VIDEO[100_000:] + b"x"
    assert_problem(
        _chunk(
            world, path, too_long, 100_000, {"Content-Range": f"bytes 100000-{len(VIDEO)}/{len(VIDEO) + 1}"}
        ),
        422,
        "bad-range",
    )
    assert_problem(
        _chunk(world, path, VIDEO[100_000:200_000], 100_000, {"Upload-Offset": "nope"}), 400, "bad-range"
    )
    assert_problem(world.call("clinician_a", "POST", f"{path}/complete", json={}), 409, "upload-incomplete")

    second = _chunk(world, path, VIDEO[100_000:], 100_000, {"Upload-Offset": "100000"})
    assert second.status_code == 200 and second.json()["offset"] == len(VIDEO)
    listed = world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()["uploads"]
    assert [(u["id"], u["offset"]) for u in listed] == [(upload["id"], len(VIDEO))]
    done = world.call("clinician_a", "POST", f"{path}/complete", json={})
    assert done.status_code == 200, done.text
    assert done.json()["checksum"] == hashlib.sha256(VIDEO).hexdigest() and done.json()["camera"] == "cam01"
    with app.state.database.sessions() as db:
        [video] = db.scalars(select(Video).where(Video.trial_id == trial["id"])).all()
        assert db.get(Upload, upload["id"]).status is UploadStatus.complete
    assert storage.local_path(video.path).read_bytes() == VIDEO
    assert stored_files(storage) == [video.path]
    assert_problem(_chunk(world, path, VIDEO[:10], 0), 409, "upload-closed")
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}/inputs").json()["uploads"] == []


def test_checksum_mismatch_discards_the_upload(world, app, scene, storage):
    trial = make_trial(world, scene)
    upload = _open(world, trial["id"], sha256=False).json()
    path = f"/trials/{trial['id']}/videos/cam01/uploads/{upload['id']}"
    corrupted = bytearray(VIDEO)
    corrupted[12345] ^= 0xFF
    assert _chunk(world, path, bytes(corrupted), 0).status_code == 200
    assert_problem(world.call("clinician_a", "POST", f"{path}/complete", json={}), 422, "checksum-required")
    problem = assert_problem(
        world.call(
            "clinician_a", "POST", f"{path}/complete", json={"sha256": hashlib.sha256(VIDEO).hexdigest()}
        ),
        422,
        "checksum-mismatch",
    )
    assert problem["actual"] == hashlib.sha256(bytes(corrupted)).hexdigest()
    assert world.call("clinician_a", "GET", path).json()["status"] == "aborted"
    assert stored_files(storage) == []
    with app.state.database.sessions() as db:
        assert db.scalars(select(Video)).all() == []


def test_limits_media_types_and_scoping(world, app, scene, storage):
    trial = make_trial(world, scene)
    app.state.settings = app.state.settings.model_copy(
        update={"upload_chunk_bytes": 1000, "max_video_bytes": 10_000}
    )
    assert_problem(_open(world, trial["id"], data=b"x" * 10_001), 413, "content-too-large")
    assert_problem(_open(world, trial["id"], camera="cam77", data=b"x" * 100), 422, "unknown-camera")
    small = b"y" * 5000
    upload = _open(world, trial["id"], data=small).json()
    path = f"/trials/{trial['id']}/videos/cam01/uploads/{upload['id']}"
    assert_problem(
        _chunk(world, path, small[:1001], 0, {"Content-Range": f"bytes 0-1000/{len(small)}"}),
        413,
        "content-too-large",
    )
    assert_problem(
        world.call(
            "clinician_a",
            "PATCH",
            path,
            content=small[:10],
            headers={"Content-Type": "video/mp4", "Upload-Offset": "0"},
        ),
        415,
        "unsupported-media-type",
    )
    for user in ("clinician_b", "manager_b"):
        assert world.call(user, "HEAD", path).status_code == 404
        assert_problem(world.call(user, "GET", path), 404, "not-found")
        assert_problem(
            _chunk(world, path, small[:10], 0, {"Upload-Offset": "0"}, user=user), 404, "not-found"
        )
        assert_problem(world.call(user, "POST", f"{path}/complete", json={}), 404, "not-found")
        assert_problem(world.call(user, "DELETE", path), 404, "not-found")
    other_camera = f"/trials/{trial['id']}/videos/cam02/uploads/{upload['id']}"
    assert_problem(world.call("clinician_a", "GET", other_camera), 404, "not-found")
    assert_problem(
        world.call("clinician_a", "GET", f"/trials/{trial['id']}/videos/cam01/uploads/..%2F..%2Fsecret"),
        404,
        "not-found",
    )
    assert _chunk(world, path, small[:1000], 0, {"Upload-Offset": "0"}).status_code == 200
    assert world.call("clinician_a", "DELETE", path).status_code == 204
    assert world.call("clinician_a", "GET", path).json()["status"] == "aborted"
    assert stored_files(storage) == []


def test_expired_uploads_are_swept(world, app, scene, storage):
    trial = make_trial(world, scene)
    upload = _open(world, trial["id"]).json()
    path = f"/trials/{trial['id']}/videos/cam01/uploads/{upload['id']}"
    assert _chunk(world, path, VIDEO[:1000], 0).status_code == 200
    assert stored_files(storage) == [f"uploads/{upload['id']}.part"]
    with app.state.database.sessions() as db:
        db.execute(update(Upload).values(expires_at=utcnow() - timedelta(seconds=1)))
        db.commit()
    assert_problem(_chunk(world, path, VIDEO[1000:2000], 1000), 409, "upload-closed")
    with app.state.database.sessions() as db:
        report = sweeps.sweep(
            db, storage, utcnow(), heartbeat_timeout_s=60, dispatch_timeout_s=60, max_attempts=3
        )
    assert list(report.expired_uploads) == [upload["id"]]
    assert world.call("clinician_a", "GET", path).json()["status"] == "aborted"
    assert stored_files(storage) == []
