"""A client that disconnects mid-upload, on a real server: the committed chunks are kept, the cut one is
dropped, a whole-file upload leaves nothing; a second writer of the same upload is refused meanwhile."""

from __future__ import annotations

import fcntl
import hashlib
import socket

import httpx

from tests.api.conftest import assert_problem
from tests.api.live_server import live_server, wait_for
from tests.api.test_uploads import artifacts, stored_files
from tests.api.trial_files import make_trial, video_bytes


def _send_partial(
    base_url: str, method: str, path: str, token: str, headers: dict[str, str], body: bytes
) -> socket.socket:
    """Open a request declaring more body than ``body`` and send only ``body``; returns the open socket."""
    host, port = base_url.removeprefix("http://").split(":")
    connection = socket.create_connection((host, int(port)))
    lines = [f"{method} /api/v1{path} HTTP/1.1", f"Host: {host}", f"Authorization: Bearer {token}"]
    lines += [f"{key}: {value}" for key, value in headers.items()]
    connection.sendall(("\r\n".join(lines) + "\r\n\r\n").encode() + body)
    return connection


def _locked(path) -> bool:
    """Whether another open file holds the part's lock (the server is writing a chunk into it)."""
    if not path.exists():
        return False
    with open(path, "rb") as handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
        return False


def test_disconnect_mid_chunk_keeps_the_committed_part(world, app, scene, storage):
    trial = make_trial(world, scene)
    video = video_bytes()
    upload = world.call(
        "clinician_a",
        "POST",
        f"/trials/{trial['id']}/videos/cam03/uploads",
        json={"size_bytes": len(video), "sha256": hashlib.sha256(video).hexdigest()},
    ).json()
    path = f"/trials/{trial['id']}/videos/cam03/uploads/{upload['id']}"
    part = storage.path(f"uploads/{upload['id']}.part")
    token = world.token("clinician_a")
    with (
        live_server(app) as base_url,
        httpx.Client(base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {token}"}) as http,
    ):
        first = http.patch(
            path,
            content=video[:80_000],
            headers={
                "Content-Type": "application/octet-stream",
                "Content-Range": f"bytes 0-79999/{len(video)}",
            },
        )
        assert first.status_code == 200 and first.json()["offset"] == 80_000
        cut = _send_partial(
            base_url,
            "PATCH",
            path,
            token,
            {
                "Content-Type": "application/octet-stream",
                "Content-Length": "120000",
                "Content-Range": f"bytes 80000-199999/{len(video)}",
            },
            video[80_000:150_000],
        )
        wait_for(lambda: _locked(part), what="the chunk being received")
        busy = http.patch(
            path,
            content=video[80_000:],
            headers={"Content-Type": "application/octet-stream", "Upload-Offset": "80000"},
        )
        assert_problem(busy, 409, "upload-busy")
        cut.close()
        wait_for(lambda: not _locked(part), what="the cut chunk to be dropped")
        assert part.stat().st_size == 80_000 and part.read_bytes() == video[:80_000]
        head = http.head(path)
        assert head.headers["upload-offset"] == "80000"
        rest = http.patch(
            path,
            content=video[80_000:],
            headers={"Content-Type": "application/octet-stream", "Upload-Offset": "80000"},
        )
        assert rest.status_code == 200 and rest.json()["offset"] == len(video)
        done = http.post(f"{path}/complete")
        assert done.status_code == 200, done.text
        assert done.json()["checksum"] == hashlib.sha256(video).hexdigest()
    [stored] = stored_files(storage)
    assert storage.local_path(stored).read_bytes() == video


def test_disconnect_mid_whole_upload_stores_nothing(world, app, scene, storage):
    trial = make_trial(world, scene)
    data = scene.files.detections.read_bytes()
    token = world.token("manager_a")
    with live_server(app) as base_url:
        cut = _send_partial(
            base_url,
            "PUT",
            f"/trials/{trial['id']}/detections",
            token,
            {"Content-Type": "application/octet-stream", "Content-Length": str(len(data))},
            data[: len(data) // 2],
        )
        temporary = storage.root / ".tmp"
        wait_for(lambda: temporary.exists() and any(temporary.iterdir()), what="the upload to start")
        cut.close()
        wait_for(lambda: not any(temporary.iterdir()), what="the temporary file to be removed")
        with httpx.Client(
            base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {token}"}
        ) as http:
            assert http.get(f"/trials/{trial['id']}/inputs").json()["detections"] is None
            assert http.get(f"/trials/{trial['id']}").json()["status"] == "created"
    assert artifacts(app, trial["id"]) == [] and stored_files(storage) == []
