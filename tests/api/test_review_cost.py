"""What the review page's four requests (the trial, its jobs, the report, the markers as f32) cost the API
per request (issue #34): the SQL statements each issues, and the hops to the thread pool each makes, counted
on a processed trial. Before: 4, 4, 6 and 6 statements (the calibration's rig and cameras loaded with every
trial and job; the jobs' total counted though the page held them all), 5, 6, 8 and 9 hops (plain-function
dependencies, the file response's reads)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import anyio.to_thread
from sqlalchemy import event

from anatomocap.db.enums import JobStatus
from anatomocap.services.runner import run_inline
from tests.api.trial_files import make_trial, upload_inputs

#: (path, query, most statements, most thread hops) of each request the review page makes on opening.
REVIEW_REQUESTS = {
    "trial": ("/trials/{id}", None, 3, 3),
    "job status": ("/jobs", {"trial_id": "{id}", "limit": 5}, 2, 3),
    "report": ("/trials/{id}/report", None, 4, 2),
    "markers f32": ("/trials/{id}/markers", {"format": "f32"}, 4, 2),
}


@contextmanager
def _counted(app, monkeypatch) -> Iterator[dict[str, int]]:
    """Counts the statements sent to the app's database and the calls to the thread pool while open."""
    counts = {"statements": 0, "hops": 0}
    run_sync = anyio.to_thread.run_sync

    def statement(*_args) -> None:
        counts["statements"] += 1

    async def hop(*args, **kwargs):
        counts["hops"] += 1
        return await run_sync(*args, **kwargs)

    event.listen(app.state.database.engine, "before_cursor_execute", statement)
    monkeypatch.setattr(anyio.to_thread, "run_sync", hop)
    try:
        yield counts
    finally:
        monkeypatch.setattr(anyio.to_thread, "run_sync", run_sync)
        event.remove(app.state.database.engine, "before_cursor_execute", statement)


def _processed_trial(world, app, scene) -> dict:
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene)
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process").json()
    assert run_inline(app.state.database, app.state.storage, job["id"]).status is JobStatus.succeeded
    return trial


def test_the_review_pages_requests_issue_few_statements_and_thread_hops(world, app, scene, monkeypatch):
    trial = _processed_trial(world, app, scene)
    for kind, (path, query, most_statements, most_hops) in REVIEW_REQUESTS.items():
        path = path.format(id=trial["id"])
        params = {name: str(value).format(id=trial["id"]) for name, value in (query or {}).items()}
        first = world.call("clinician_a", "GET", path, params=params)  # the token's last use is noted once
        with _counted(app, monkeypatch) as counts:
            again = world.call("clinician_a", "GET", path, params=params)
        assert again.status_code == first.status_code == 200, again.text
        assert again.content == first.content, kind
        assert counts["statements"] <= most_statements, (kind, counts)
        assert counts["hops"] <= most_hops, (kind, counts)


def test_the_review_pages_documents_are_whole(world, app, scene):
    trial = _processed_trial(world, app, scene)
    read = world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()
    assert read == trial | {"status": "processed", "frame_rate": read["frame_rate"]} and read["frame_rate"] > 0
    assert read["rig_id"] == world.call("clinician_a", "GET", f"/calibrations/{trial['calibration_id']}").json()[
        "rig_id"]
    jobs = world.call("clinician_a", "GET", "/jobs", params={"trial_id": trial["id"], "limit": 5}).json()
    assert jobs["total"] == 1 and jobs["items"][0]["trial_id"] == trial["id"]
    assert jobs["items"][0]["config"] and jobs["items"][0]["status"] == "succeeded"
    report = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report")
    assert report.headers["content-disposition"] == f'inline; filename="trial-{trial["id"]}-report.json"'
    assert report.headers["etag"] and report.headers["last-modified"] and report.json()["simulated"] is True
    assert report.headers["content-length"] == str(len(report.content))
    part = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report", headers={"Range": "bytes=0-9"})
    assert part.status_code == 206 and part.content == report.content[:10]
    markers = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "f32"})
    assert markers.content.startswith(b"AMF1") and markers.headers["content-type"] == "application/octet-stream"
