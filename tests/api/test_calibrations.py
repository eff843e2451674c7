"""Calibration upload (Pose2Sim/anipose TOML), validation, activation one per rig, download."""

from __future__ import annotations

import hashlib
import io
import tomllib

import numpy as np
import pytest
import tomli_w
from PIL import Image

from anatomocap.io.calibration_toml import calibration_toml_text, parse_calibration_toml, read_calibration_toml
from tests.api.calibration_files import NAMES, ring_rig, ring_toml
from tests.api.conftest import API, assert_problem

POSE2SIM_CALIB = "video/pose2sim-demo/calibration/Calib_qualisys.toml"


def _rig(world, cameras=NAMES, manager="manager_a", name="ring"):
    response = world.call(manager, "POST", "/rigs", json={"name": name, "cameras": list(cameras)})
    assert response.status_code == 201, response.text
    return response.json()


def _upload(
    world, rig_id, data: bytes, filename="calib.toml", media_type="application/toml", user="manager_a"
):
    return world.call(
        user,
        "POST",
        "/calibrations",
        data={"rig_id": str(rig_id)},
        files={"file": (filename, data, media_type)},
    )


def _assert_same_cameras(stored: list[dict], rig) -> None:
    assert [c["name"] for c in stored] == list(rig.names)
    for entry, camera in zip(stored, rig, strict=True):
        assert tuple(entry["size_px"]) == camera.size_px
        np.testing.assert_allclose(entry["matrix"], camera.matrix, rtol=0, atol=1e-12)
        np.testing.assert_allclose(entry["distortion"], camera.distortion, rtol=0, atol=1e-15)
        np.testing.assert_allclose(entry["rotation"], camera.rotation, rtol=0, atol=1e-15)
        np.testing.assert_allclose(entry["translation_m"], camera.translation, rtol=0, atol=1e-15)
        assert entry["fisheye"] == camera.fisheye


def test_upload_stores_a_draft_in_the_rigs_camera_order(world):
    rig = _rig(world, cameras=("cam_c", "cam_a", "cam_b"))
    data = ring_toml()
    response = _upload(world, rig["id"], data, user="clinician_a")
    assert response.status_code == 201, response.text
    calibration = response.json()
    assert calibration["status"] == "draft" and calibration["method"] == "toml-import"
    assert calibration["checksum"] == hashlib.sha256(data).hexdigest()
    assert calibration["source_name"] == "calib.toml"
    _assert_same_cameras(calibration["cameras"], ring_rig().subset(["cam_c", "cam_a", "cam_b"]))
    assert response.headers["location"].endswith(f"/api/v1/calibrations/{calibration['id']}")
    assert world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}").json() == calibration

    download = world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/toml")
    assert download.status_code == 200 and download.headers["content-type"].startswith("application/toml")
    _assert_same_cameras(calibration["cameras"], parse_calibration_toml(download.text))


def test_rig_without_cameras_takes_the_files(world):
    rig = _rig(world, cameras=())
    assert _upload(world, rig["id"], ring_toml()).status_code == 201
    cameras = world.call("manager_a", "GET", f"/rigs/{rig['id']}").json()["cameras"]
    assert [(c["name"], c["index"]) for c in cameras] == [(n, i) for i, n in enumerate(NAMES)]


def test_real_pose2sim_calibration(world, shared_data):
    path = shared_data / POSE2SIM_CALIB
    rig = _rig(world, cameras=())
    response = _upload(world, rig["id"], path.read_bytes(), filename=path.name, media_type="text/plain")
    assert response.status_code == 201, response.text
    _assert_same_cameras(response.json()["cameras"], read_calibration_toml(path))


def _edited(edit) -> bytes:
    document = tomllib.loads(ring_toml().decode())
    edit(document)
    return tomli_w.dumps(document).encode()


def _corrupt_files() -> dict[str, bytes]:
    return {
        "not-toml": b"[cam_a\nname = ",
        "missing-field": _edited(lambda d: d["cam_a"].pop("matrix")),
        "singular": _edited(
            lambda d: d["cam_a"].update(matrix=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0, 0, 1.0]])
        ),
        "not-utf8": b"\xff\xfe" + ring_toml().decode().encode("utf-16-le"),
        "one-camera": _edited(lambda d: [d.pop(name) for name in NAMES[1:]]),
        "other-cameras": ring_toml(names=("cam_a", "cam_b", "cam_x")),
    }


@pytest.mark.parametrize("case", list(_corrupt_files()))
def test_corrupt_files_are_clear_problems_and_store_nothing(world, case):
    rig = _rig(world, cameras=() if case != "other-cameras" else NAMES)
    response = _upload(world, rig["id"], _corrupt_files()[case], filename="../../secret/dir/broken.toml")
    problem = assert_problem(response, 422, "invalid-calibration")
    assert problem["source"] == "broken.toml" and problem["detail"].startswith("broken.toml: ")
    if case == "missing-field":
        assert problem["camera"] == "cam_a" and problem["missing"] == ["matrix"]
    if case == "singular":
        assert problem["camera"] == "cam_a" and problem["field"] == "matrix"
    if case == "other-cameras":
        assert problem["missing"] == ["cam_c"] and problem["unexpected"] == ["cam_x"]
    assert world.call("manager_a", "GET", "/calibrations").json()["total"] == 0
    assert len(world.call("manager_a", "GET", f"/rigs/{rig['id']}").json()["cameras"]) == (
        0 if case != "other-cameras" else 3
    )
    assert (
        world.call("manager_a", "GET", "/audit-log", params={"target_type": "calibration"}).json()["total"]
        == 0
    )


def test_upload_refusals(world, app):
    rig = _rig(world)
    assert_problem(
        _upload(world, rig["id"], b"\x89PNG....", filename="calib.png", media_type="image/png"),
        415,
        "unsupported-media-type",
    )
    limit = app.state.settings.max_calibration_bytes
    padded = ring_toml() + b"#" * limit
    problem = assert_problem(_upload(world, rig["id"], padded), 413, "content-too-large")
    assert problem["limit_bytes"] == limit
    assert_problem(
        world.call("manager_a", "POST", "/calibrations", json={"rig_id": rig["id"]}),
        415,
        "unsupported-media-type",
    )
    missing = world.call("manager_a", "POST", "/calibrations", files={"file": ("c.toml", ring_toml())})
    assert "rig_id" in {e["field"] for e in assert_problem(missing, 422, "validation-error")["errors"]}
    other_lab = _rig(world, manager="manager_b")
    assert_problem(_upload(world, other_lab["id"], ring_toml()), 404, "not-found")
    assert world.call("admin", "GET", "/calibrations").json()["total"] == 0
    stored = _upload(world, rig["id"], ring_toml(), filename="C:\\Users\\lab\\..\\calib 2.toml").json()
    assert stored["source_name"] == "calib 2.toml"


def test_one_active_calibration_per_rig(world):
    rig, other = _rig(world), _rig(world, name="other ring")
    ids = [_upload(world, rig["id"], ring_toml()).json()["id"] for _ in range(2)]
    other_id = _upload(world, other["id"], ring_toml()).json()["id"]
    activated = world.call("manager_a", "POST", f"/calibrations/{ids[0]}/activate").json()
    assert activated["status"] == "active" and activated["activated_at"] is not None
    assert world.call("manager_a", "POST", f"/calibrations/{ids[0]}/activate").json() == activated
    world.call("manager_a", "POST", f"/calibrations/{other_id}/activate")
    world.call("manager_a", "POST", f"/calibrations/{ids[1]}/activate")

    def statuses():
        items = world.call("manager_a", "GET", "/calibrations", params={"rig_id": rig["id"]}).json()["items"]
        return {c["id"]: c["status"] for c in items}

    assert statuses() == {ids[0]: "retired", ids[1]: "active"}
    assert world.call("manager_a", "GET", f"/calibrations/{other_id}").json()["status"] == "active"
    active = world.call("manager_a", "GET", "/calibrations", params={"status": "active"}).json()
    assert {c["id"] for c in active["items"]} == {ids[1], other_id}
    assert world.call("manager_a", "POST", f"/calibrations/{ids[0]}/activate").status_code == 200
    assert statuses() == {ids[0]: "active", ids[1]: "retired"}
    assert world.call("manager_a", "POST", f"/calibrations/{ids[0]}/retire").json()["status"] == "retired"
    assert set(statuses().values()) == {"retired"}
    assert_problem(world.call("manager_a", "DELETE", f"/calibrations/{ids[0]}"), 409, "not-draft")
    assert_problem(world.call("manager_b", "POST", f"/calibrations/{ids[1]}/activate"), 404, "not-found")
    log = world.call(
        "manager_a", "GET", "/audit-log", params={"target_type": "calibration", "target_id": ids[0]}
    ).json()
    assert [e["action"] for e in log["items"]] == ["retire", "activate", "retire", "activate", "create"]


def test_an_imported_calibration_has_a_camera_map_from_its_extrinsics_and_no_coverage(world, shared_data):
    path = shared_data / POSE2SIM_CALIB
    rig = _rig(world, cameras=())
    calibration = _upload(world, rig["id"], path.read_bytes(), filename=path.name).json()
    report = world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/report").json()
    assert report["camera_map_url"].endswith(f"/calibrations/{calibration['id']}/report/camera-map.png")
    assert report["coverage_url"] is None
    png = world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/report/camera-map.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    image = Image.open(io.BytesIO(png.content))
    assert image.size[0] > 300 and np.asarray(image.convert("L")).std() > 5  # drawn, not blank
    assert_problem(world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/report/coverage.png"),
                   404, "not-found")
    assert_problem(world.call("manager_b", "GET", f"/calibrations/{calibration['id']}/report/camera-map.png"),
                   404, "not-found")


def test_an_imported_toml_keeps_the_coverage_and_offsets_its_metadata_records(world):
    rig = ring_rig(NAMES)
    width, height = rig.cameras[0].size_px
    grid = ["#" * 16] * 3 + ["." * 16] * 6  # the top third of a 1920×1080 image covered, 120 px cells
    metadata = {"time_offsets_s": {NAMES[0]: 0.001},
                "image_coverage": {NAMES[0]: {"grid": grid, "cell_px": max(width, height) / 16}}}
    data = calibration_toml_text(rig, metadata=metadata).encode()
    calibration = _upload(world, _rig(world)["id"], data)
    assert calibration.status_code == 201, calibration.text
    quality = calibration.json()["quality"]
    assert quality["cameras"][0] == {"name": NAMES[0], "time_offset_s": 0.001,
                                     "image_coverage": {"share": pytest.approx(1 / 3), "cell_px": 120.0,
                                                        "low": True, "grid": grid}}
    assert "cover only 33%" in quality["notes"][0]
    assert quality["cameras"][1]["image_coverage"] is None and quality["cameras"][1]["time_offset_s"] == 0.0
    report = world.call("clinician_a", "GET", f"/calibrations/{calibration.json()['id']}/report").json()
    assert report["coverage_url"] is not None
    metadata["image_coverage"][NAMES[0]]["grid"] = grid[:8]
    response = _upload(world, _rig(world, name="other")["id"], calibration_toml_text(rig, metadata=metadata).encode())
    assert "not 9 rows of 16" in assert_problem(response, 422, "invalid-calibration")["detail"]


def test_calibration_routes_are_documented(world):
    document = world.client.get(f"{API}/openapi.json").json()
    assert (
        "application/toml"
        in document["paths"]["/api/v1/calibrations/{calibration_id}/toml"]["get"]["responses"]["200"][
            "content"
        ]
    )
