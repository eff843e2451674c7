"""Regression tests of the independent probe's findings (issue 16), one per finding, each reproducing the
probe's request and asserting a 4xx problem of its type with nothing stored."""

from __future__ import annotations

import hashlib
import os
import threading
import time

import httpx
import numpy as np

from anatomocap.db.models import Upload
from anatomocap.services import resumable_uploads
from tests.api.conftest import API, assert_problem
from tests.api.live_server import live_server
from tests.api.trial_files import make_trial, video_bytes


def test_finding_2_concurrent_chunks_of_one_range_keep_offset_and_part_together(world, app, scene, storage,
                                                                               monkeypatch):
    """Four PATCHes of the same range with unequal lengths: the committed offset is always the part's length,
    a refused chunk leaves the part alone, and the upload completes with the right bytes."""
    trial = make_trial(world, scene)
    video = video_bytes()  # a real video (probed at completion), 2.7 MB
    opened = world.call("clinician_a", "POST", f"/trials/{trial['id']}/videos/cam01/uploads",
                        json={"size_bytes": len(video), "content_type": "video/mp4",
                              "sha256": hashlib.sha256(video).hexdigest()})
    assert opened.status_code == 201, opened.text
    path = f"{API}/trials/{trial['id']}/videos/cam01/uploads/{opened.json()['id']}"
    commit_chunk = resumable_uploads.commit_chunk

    def slow_commit(*args, **kwargs):  # widens the window between the part's bytes and the offset
        time.sleep(0.3)
        return commit_chunk(*args, **kwargs)

    monkeypatch.setattr(resumable_uploads, "commit_chunk", slow_commit)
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
        monkeypatch.setattr(resumable_uploads, "commit_chunk", commit_chunk)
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


HUGE = 2**70


def test_finding_4_integers_beyond_64_bits_are_validation_errors(world, scene):
    make_trial(world, scene)
    for path, params in ((f"/subjects/{HUGE}", None), ("/subjects", {"offset": HUGE}),
                         (f"/trials/{HUGE}/inputs", None), ("/jobs", {"trial_id": HUGE}),
                         (f"/trials/{HUGE}/kinematics", None), (f"/trials/{HUGE}/kinematics/gait.json", None),
                         (f"/calibrations/{HUGE}/report/coverage.png", None)):
        assert_problem(world.call("manager_a", "GET", path, params=params), 422, "validation-error")
    body = {"subject_id": HUGE, "date": "2024-03-04"}
    assert_problem(world.call("manager_a", "POST", "/sessions", json=body), 422, "validation-error")
    assert world.call("manager_a", "GET", "/sessions").json()["total"] == 1


def _nested_metadata_npz(tmp_path, depth: int) -> bytes:
    path = tmp_path / "deep.npz"
    np.savez(path, keypoints=np.zeros((4, 2, 1, 3), np.float32), camera_names=np.array(["a", "b", "c", "d"]),
             keypoint_names=np.array(["k"]), frame_rate=np.float64(50.0),
             metadata_json=np.array("[" * depth + "]" * depth))
    return path.read_bytes()


def test_finding_5_deep_nesting_non_zip_checkpoints_and_nan_are_client_errors(world, app, scene, storage, tmp_path):
    trial = make_trial(world, scene)
    rig_id = world.call("manager_a", "GET", f"/trials/{trial['id']}").json()["rig_id"]
    deep_toml = "a = " + "[" * 200_000 + "]" * 200_000
    response = world.call("manager_a", "POST", "/calibrations", data={"rig_id": str(rig_id)},
                          files={"file": ("calib.toml", deep_toml.encode(), "application/toml")})
    assert "nested too deeply" in assert_problem(response, 422, "invalid-calibration")["detail"]
    response = world.call("manager_a", "PUT", f"/trials/{trial['id']}/detections",
                          content=_nested_metadata_npz(tmp_path, 100_000),
                          headers={"Content-Type": "application/octet-stream"})
    assert "nested too deeply" in assert_problem(response, 422, "invalid-detections")["detail"]
    response = world.call("manager_a", "POST", "/detector-models", params={"name": "junk"},
                          content=b"\x80\x02}q\x00." + bytes(200), headers={"Content-Type": "application/octet-stream"})
    problem = assert_problem(response, 422, "invalid-checkpoint")
    assert str(storage.root) not in response.text and "/" not in problem["source"]  # finding 10: no path
    for settings_body in ('{"triangulation": {"acceptance_limit_mm": NaN}}',
                          '{"joint_centres": {"shoulder_fraction": Infinity}}'):
        response = world.call("manager_a", "POST", f"/trials/{trial['id']}/process", content=settings_body,
                              headers={"Content-Type": "application/json"})
        assert "not a JSON number" in assert_problem(response, 400, "invalid-json")["detail"]
    assert world.call("manager_a", "GET", "/jobs").json()["total"] == 0
    assert world.call("manager_a", "GET", "/detector-models").json()["total"] == 0
    assert world.call("manager_a", "GET", f"/trials/{trial['id']}/inputs").json()["detections"] is None


def test_finding_8_values_are_refused_not_changed_or_unbounded(world, scene):
    trial = make_trial(world, scene)
    rig_id = world.call("manager_a", "GET", f"/trials/{trial['id']}").json()["rig_id"]
    state = {"status": "idle", "message": "", "cameras": [], "free_disk_bytes": 1, "spool_bytes": 0,
             "spool_trials": []}
    agent = world.call("clinician_a", "POST", "/agents", json={"rig_id": rig_id, "name": "pc", "state": state})
    assert agent.status_code == 201, agent.text
    beat = world.call("clinician_a", "PUT", f"/agents/{agent.json()['id']}/state",
                      json={**state, "spool_trials": list(range(300_000))})
    assert_problem(beat, 422, "validation-error")
    report = (f'{{"agent_id": {agent.json()["id"]}, "report": {{"ok": true, "frame_rate": 60.0, '
              '"tolerance_s": Infinity, "frame_counts": {}, "problems": []}}')
    response = world.call("clinician_a", "PUT", f"/trials/{trial['id']}/capture", content=report,
                          headers={"Content-Type": "application/json"})
    assert_problem(response, 400, "invalid-json")
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}/capture").status_code == 404
    response = world.call("clinician_a", "POST", "/subjects", json={"code": "S02", "notes": "a\x00b"})
    assert_problem(response, 422, "validation-error")
    assert world.call("clinician_a", "GET", "/subjects", params={"code": "S02"}).json()["total"] == 0


def test_finding_7_a_calibration_cannot_give_a_rig_cameras_it_could_not_have(world, scene):
    rig = world.call("manager_a", "POST", "/rigs", json={"name": "empty"}).json()
    text = scene.files.calibration.read_text()
    hostile = "../../../etc/x<script>" + "y" * 317
    renamed = text.replace(f'name = "{scene.camera_names[0]}"', f'name = "{hostile}"', 1)
    assert hostile in renamed

    def upload(user: str, toml: str):
        return world.call(user, "POST", "/calibrations", data={"rig_id": str(rig["id"])},
                          files={"file": ("calib.toml", toml.encode(), "application/toml")})

    assert_problem(upload("manager_a", renamed), 422, "invalid-camera-name")
    assert_problem(upload("clinician_a", text), 403, "forbidden")  # as PUT /rigs/{id}/cameras
    shown = world.call("manager_a", "GET", f"/rigs/{rig['id']}").json()
    assert shown["cameras"] == [] and world.call("manager_a", "GET", "/calibrations").json()["total"] == 0
    assert upload("manager_a", text).status_code == 201


def test_finding_9_another_labs_model_is_refused_even_when_detections_make_it_unused(world, app, scene):
    trial = make_trial(world, scene)
    other = make_trial(world, scene, manager="manager_b", code="B01", rig_name="ring b")
    response = world.call("manager_a", "PUT", f"/trials/{trial['id']}/detections",
                          content=scene.files.detections.read_bytes(),
                          headers={"Content-Type": "application/octet-stream"})
    assert response.status_code == 200, response.text
    from anatomocap.db.models import DetectorModel

    with app.state.database.sessions() as db:
        lab_b = world.lab_ids["B"]
        model = DetectorModel(lab_id=lab_b, name="b's model", kind="keypoint-rcnn", keypoint_names=[], path="x.pt",
                              checksum="0" * 64, is_enabled=True)
        db.add(model)
        db.commit()
        model_id = model.id
    assert other["id"] != trial["id"]
    response = world.call("manager_a", "POST", f"/trials/{trial['id']}/process",
                          json={"stages": ["triangulate"], "detector": f"model:{model_id}"})
    assert_problem(response, 422, "unknown-detector-model")
    assert world.call("manager_a", "GET", "/jobs").json()["total"] == 0


def test_finding_10_private_files_and_an_access_log_without_query_strings(settings, app, caplog):
    import logging
    import stat

    from anatomocap.api.access_log import ACCESS_LOGGER

    assert stat.S_IMODE(settings.data_dir.stat().st_mode) == 0o700
    if settings.database_url.startswith("sqlite:///"):
        database = settings.database_url.removeprefix("sqlite:///")
        assert stat.S_IMODE(os.stat(database).st_mode) == 0o600
    with caplog.at_level(logging.INFO, logger=ACCESS_LOGGER):
        logging.getLogger(ACCESS_LOGGER).info('%s - "%s %s HTTP/%s" %d', "127.0.0.1:5", "GET",
                                              "/api/v1/trials?access_token=amc_secret", "1.1", 200)
    assert "amc_secret" not in caplog.text and "/api/v1/trials" in caplog.text
