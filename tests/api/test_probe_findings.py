"""Regression tests of the independent probe's findings (issue 16), one per finding, each reproducing the
probe's request and asserting a 4xx problem of its type with nothing stored."""

from __future__ import annotations

import hashlib
import os
import threading
import time

import httpx

from anatomocap.db.models import Upload
from anatomocap.services import uploads
from tests.api.conftest import API
from tests.api.live_server import live_server
from tests.api.trial_files import make_trial


def test_finding_2_concurrent_chunks_of_one_range_keep_offset_and_part_together(world, app, scene, storage,
                                                                               monkeypatch):
    """Four PATCHes of the same range with unequal lengths: the committed offset is always the part's length,
    a refused chunk leaves the part alone, and the upload completes with the right bytes."""
    trial = make_trial(world, scene)
    video = os.urandom(1_500_000)
    opened = world.call("clinician_a", "POST", f"/trials/{trial['id']}/videos/cam01/uploads",
                        json={"size_bytes": len(video), "content_type": "video/mp4",
                              "sha256": hashlib.sha256(video).hexdigest()})
    assert opened.status_code == 201, opened.text
    path = f"{API}/trials/{trial['id']}/videos/cam01/uploads/{opened.json()['id']}"
    commit_chunk = uploads.commit_chunk

    def slow_commit(*args, **kwargs):  # widens the window between the part's bytes and the offset
        time.sleep(0.3)
        return commit_chunk(*args, **kwargs)

    monkeypatch.setattr(uploads, "commit_chunk", slow_commit)
    headers = world.headers("clinician_a") | {"Content-Type": "application/octet-stream"}
    answers: dict[int, httpx.Response] = {}
    with live_server(app) as base:
        def send(index: int, length: int) -> None:
            answers[index] = httpx.patch(f"{base}{path}", content=video[:length], timeout=30,
                                         headers=headers | {"Content-Range": f"bytes 0-{length - 1}/{len(video)}"})

        threads = [threading.Thread(target=send, args=(index, length))
                   for index, length in enumerate((1_000_000, 500_000, 1_000_000, 500_000))]
        for thread in threads:
            thread.start()
            time.sleep(0.08)
        for thread in threads:
            thread.join()
        monkeypatch.setattr(uploads, "commit_chunk", commit_chunk)
        statuses = sorted(answer.status_code for answer in answers.values())
        assert statuses.count(200) == 1 and all(s == 409 for s in statuses if s != 200), statuses
        for answer in answers.values():
            if answer.status_code == 409:
                assert answer.json()["type"] in ("offset-mismatch", "upload-busy")
        offset = int(httpx.head(f"{base}{path}", headers=headers).headers["upload-offset"])
        with app.state.database.sessions() as db:
            temp_path = db.get_one(Upload, opened.json()["id"]).temp_path
        assert storage.part_size(temp_path) == offset  # the probe: offset 1,000,000, part 500,000
        rest = httpx.patch(f"{base}{path}", content=video[offset:], timeout=30,
                           headers=headers | {"Content-Range": f"bytes {offset}-{len(video) - 1}/{len(video)}"})
        assert rest.status_code == 200, rest.text
        done = httpx.post(f"{base}{path}/complete", headers=world.headers("clinician_a"), timeout=30)
        assert done.status_code == 200, done.text
