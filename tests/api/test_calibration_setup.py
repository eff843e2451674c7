"""Setting up a rig for the real demo (issue #30, item 5): a Qualisys ``.qca.txt`` imported through the
API, rig cameras matched to a file's as ``detect`` matches video names, rigs renamed, retired and deleted
only when nothing refers to them, and an imported calibration's coverage from a trial's detections."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.io.calibration_qca import read_calibration_qca
from anatomocap.io.calibration_toml import read_calibration_toml
from tests.api import trial_files
from tests.api.conftest import assert_problem

DEMO = "video/pose2sim-demo/calibration"
VIDEO_NAMES = ("cam01", "cam02", "cam03", "cam04")  # as the demo's videos: cam01.mp4 …


def _ok(response, status=201):
    assert response.status_code == status, response.text
    return response.json()


def _rig(world, cameras, name="demo", user="manager_a"):
    return _ok(world.call(user, "POST", "/rigs", json={"name": name, "cameras": list(cameras)}))


def _upload(world, rig_id, path, media_type="text/plain", user="manager_a"):
    return world.call(user, "POST", "/calibrations", data={"rig_id": str(rig_id)},
                      files={"file": (path.name, path.read_bytes(), media_type)})


def _audit(world, target_type, target_id):
    entries = _ok(world.call("manager_a", "GET", "/audit-log", params={"target_type": target_type,
                                                                   "target_id": target_id}), 200)["items"]
    return [(e["action"], e["details"]) for e in entries]


def test_the_demos_qca_export_imports_on_a_rig_named_like_the_videos(world, shared_data):
    path = shared_data / DEMO / "Calib.qca.txt"
    rig = _rig(world, VIDEO_NAMES)
    calibration = _ok(_upload(world, rig["id"], path))
    assert calibration["method"] == "qca-import" and calibration["source_name"] == "Calib.qca.txt"
    expected = read_calibration_qca(path)
    assert [c["name"] for c in calibration["cameras"]] == list(VIDEO_NAMES) == list(expected.names)
    for stored, camera in zip(calibration["cameras"], expected, strict=True):
        assert stored["file_name"] is None
        np.testing.assert_allclose(stored["matrix"], camera.matrix, rtol=0, atol=1e-9)
        np.testing.assert_allclose(stored["translation_m"], camera.translation, rtol=0, atol=1e-12)
    # The Qualisys file and Pose2Sim's TOML of it place the cameras alike (centres within 1 mm).
    toml = read_calibration_toml(shared_data / DEMO / "Calib_qualisys.toml")
    np.testing.assert_allclose(expected.centers_world, toml.centers_world, atol=1e-3)


def test_a_rig_named_like_the_videos_takes_a_calibration_that_spells_them_cam_01(world, shared_data):
    rig = _rig(world, VIDEO_NAMES)
    calibration = _ok(_upload(world, rig["id"], shared_data / DEMO / "Calib_qualisys.toml"))
    assert [(c["name"], c["file_name"]) for c in calibration["cameras"]] == [
        (name, f"cam_{name[3:]}") for name in VIDEO_NAMES]
    assert _audit(world, "calibration", calibration["id"])[0][1]["renamed"] == {
        f"cam_{name[3:]}": name for name in VIDEO_NAMES}
    _ok(world.call("manager_a", "POST", f"/calibrations/{calibration['id']}/activate"), 200)
    assert "cam01" in world.call("manager_a", "GET", f"/calibrations/{calibration['id']}/toml").text


def test_cameras_that_match_no_rig_camera_are_named(world, shared_data):
    rig = _rig(world, ("cam01", "cam02", "cam03", "cam05"))
    problem = assert_problem(_upload(world, rig["id"], shared_data / DEMO / "Calib.qca.txt"), 422,
                             "invalid-calibration")
    assert problem["missing"] == ["cam05"] and problem["unexpected"] == ["cam04"]
    assert "without case and punctuation" in problem["detail"]
    assert _ok(world.call("manager_a", "GET", "/calibrations", params={"rig_id": rig["id"]}), 200)["items"] == []


def test_a_qca_with_a_document_type_is_refused(world, tmp_path):
    path = tmp_path / "bomb.qca.txt"
    path.write_text('<?xml version="1.0"?><!DOCTYPE c [<!ENTITY a "aaaaaaaa">]><calibration><cameras>'
                    "<camera serial='&a;'/></cameras></calibration>")
    problem = assert_problem(_upload(world, _rig(world, VIDEO_NAMES)["id"], path, media_type="application/xml"),
                             422, "invalid-calibration")
    assert "DOCTYPE" in problem["detail"]


def test_a_retired_rig_is_offered_for_no_new_trial_and_kept_for_old_ones(world, scene):
    trial = trial_files.make_trial(world, scene, user="clinician_a")
    rig_id = _ok(world.call("clinician_a", "GET", f"/trials/{trial['id']}"), 200)["rig_id"]
    assert_problem(world.call("clinician_a", "POST", f"/rigs/{rig_id}/retire"), 403, "forbidden")
    renamed = _ok(world.call("manager_a", "PATCH", f"/rigs/{rig_id}", json={"name": "old ring"}), 200)
    assert renamed["name"] == "old ring"
    retired = _ok(world.call("manager_a", "POST", f"/rigs/{rig_id}/retire"), 200)
    assert retired["retired_at"] is not None
    assert _ok(world.call("clinician_a", "GET", "/rigs"), 200)["items"] == []
    listed = _ok(world.call("clinician_a", "GET", "/rigs", params={"include_retired": True}), 200)["items"]
    assert [r["id"] for r in listed] == [rig_id]
    problem = assert_problem(world.call("clinician_a", "POST", "/trials", json={
        "session_id": trial["session_id"], "rig_id": rig_id, "kind": "validation"}), 409, "rig-retired")
    assert "old ring" in problem["detail"]
    assert _ok(world.call("clinician_a", "GET", f"/trials/{trial['id']}"), 200)["id"] == trial["id"]
    _ok(world.call("manager_a", "POST", f"/rigs/{rig_id}/restore"), 200)
    assert [r["id"] for r in _ok(world.call("clinician_a", "GET", "/rigs"), 200)["items"]] == [rig_id]
    actions = [action for action, _ in _audit(world, "rig", rig_id)]
    assert actions[:3] == ["restore", "retire", "update"]
    assert_problem(world.call("manager_b", "POST", f"/rigs/{rig_id}/retire"), 404, "not-found")


def test_a_rig_is_deleted_only_when_nothing_refers_to_it(world, scene):
    trial = trial_files.make_trial(world, scene)
    rig_id = _ok(world.call("manager_a", "GET", f"/trials/{trial['id']}"), 200)["rig_id"]
    problem = assert_problem(world.call("manager_a", "DELETE", f"/rigs/{rig_id}"), 409, "in-use")
    assert problem["references"] == {"calibrations": 1, "trials": 1}
    assert "1 calibrations, 1 trials" in problem["detail"] and "retire it" in problem["detail"]
    empty = _rig(world, VIDEO_NAMES, name="spare")
    assert world.call("manager_a", "DELETE", f"/rigs/{empty['id']}").status_code == 204
    assert _audit(world, "rig", empty["id"])[0] == ("delete", {"name": "spare"})


def test_an_imported_calibrations_coverage_comes_from_a_trials_detections(world, scene):
    trial = trial_files.make_trial(world, scene)
    calibration_id = _ok(world.call("manager_a", "GET", f"/trials/{trial['id']}"), 200)["calibration_id"]
    before = _ok(world.call("manager_a", "GET", f"/calibrations/{calibration_id}/report"), 200)
    assert before["coverage_source"] == "none" and before["coverage_url"] is None
    assert "imported from a file" in before["coverage_note"]

    trial_files.upload_inputs(world, "manager_a", trial["id"], scene, ground_truth=False)
    report = _ok(world.call("manager_a", "GET", f"/calibrations/{calibration_id}/report"), 200)
    assert report["coverage_source"] == "detections" and report["coverage_trial_id"] == trial["id"]
    assert f"trial {trial['id']}" in report["coverage_note"]
    shares = {c["camera"]: c["share"] for c in report["image_coverage"]}
    assert list(shares) == scene.camera_names
    # A person seen whole in every camera covers some of each image, never all of it.
    assert all(0 < share < 0.5 for share in shares.values()), shares
    png = world.call("manager_a", "GET", f"/calibrations/{calibration_id}/report/coverage.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert_problem(world.call("manager_b", "GET", f"/calibrations/{calibration_id}/report"), 404, "not-found")


@pytest.mark.parametrize("path", ["/rigs/1/retire", "/rigs/1/restore"])
def test_rig_retirement_needs_a_sign_in(world, path):
    assert_problem(world.client.post(f"/api/v1{path}"), 401, "not-authenticated")
