"""Calibration jobs: a lab manager uploads a wand recording of a rig (a subsample of the real MCalib record),
the ``calibrate`` stage fits it, and a draft calibration with its report and camera map appears; bad uploads
are refused with a problem and store nothing."""

from __future__ import annotations

import io
import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from sqlalchemy import func, make_url, select

from anatomocap.core.calibration.frames import leading_split
from anatomocap.core.calibration.quality import triangulate_wand
from anatomocap.db.models import Calibration, Job
from anatomocap.io.calibration_inputs import read_wand_npz
from anatomocap.io.calibration_toml import read_calibration_toml
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem

WAND = "calibration/mcalib-benchmark-first60s/wand.npz"
FRAMES = 600
FIT_FRACTION = 0.5
MOCAP_PER_FRAME = 4  # 200 Hz mocap, 50 Hz video


@pytest.fixture(scope="module")
def wand_bytes(shared_data: Path, tmp_path_factory) -> bytes:
    """The first FRAMES video frames of the real recording (and the mocap samples they span), as .npz bytes."""
    with np.load(shared_data / WAND, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["centroids_px"] = arrays["centroids_px"][:FRAMES]
    arrays["mocap_marker_mm"] = arrays["mocap_marker_mm"][:FRAMES * MOCAP_PER_FRAME + 8]
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _camera_names(data: bytes) -> list[str]:
    with np.load(io.BytesIO(data), allow_pickle=False) as arrays:
        return [str(name) for name in arrays["camera_ids"]]


def _rig(world, cameras, manager="manager_a", name="mcalib"):
    response = world.call(manager, "POST", "/rigs", json={"name": name, "cameras": list(cameras)})
    assert response.status_code == 201, response.text
    return response.json()


def _calibrate(world, rig_id, data: bytes, user="manager_a", **params):
    return world.call(user, "POST", f"/rigs/{rig_id}/calibrations/mocap", params=params, content=data,
                      headers={"Content-Type": "application/octet-stream"})


def _stored_files(settings) -> list[Path]:
    return [p for p in Path(settings.storage_dir).rglob("*") if p.is_file()]


def _broker_messages(settings) -> list[dict]:
    path = make_url(settings.broker_url.split("+", 1)[1]).database
    with sqlite3.connect(path) as broker:
        return [json.loads(payload) for (payload,) in broker.execute("SELECT payload FROM kombu_message")]


def test_a_wand_recording_becomes_a_draft_calibration_with_its_report(world, app, settings, wand_bytes,
                                                                      tmp_path):
    names = _camera_names(wand_bytes)
    rig = _rig(world, names)
    response = _calibrate(world, rig["id"], wand_bytes, fit_fraction=FIT_FRACTION)
    assert response.status_code == 202, response.text
    job = response.json()
    assert response.headers["location"].endswith(f"/api/v1/jobs/{job['id']}")
    assert job["status"] == "queued" and job["stages"] == ["calibrate"] and job["trial_id"] is None
    assert job["rig_id"] == rig["id"] and job["calibration_id"] is None
    assert job["config"]["fit"] == {"fit_fraction": FIT_FRACTION, "interleave": None}
    assert job["config"]["inputs"]["wand"]["n_frames"] == FRAMES
    [message] = _broker_messages(settings)
    assert message["headers"]["task"] == "anatomocap.calibrate" and message["headers"]["argsrepr"] == \
        f"[{job['id']}]"
    assert message["properties"]["delivery_info"]["routing_key"] == "cpu"
    # A clinician of the lab sees the job; another lab does not.
    assert world.call("clinician_a", "GET", f"/jobs/{job['id']}").json()["status"] == "queued"
    assert_problem(world.call("manager_b", "GET", f"/jobs/{job['id']}"), 404, "not-found")

    run_inline(app.state.database, app.state.storage, job["id"])
    done = world.call("manager_a", "GET", f"/jobs/{job['id']}").json()
    assert done["status"] == "succeeded" and done["progress"] == 1.0 and done["problem"] is None, done
    assert done["timings"]["calibrate"] > 0

    calibration = world.call("manager_a", "GET", f"/calibrations/{done['calibration_id']}").json()
    assert calibration["status"] == "draft" and calibration["method"] == "mocap"
    assert calibration["rig_id"] == rig["id"] and [c["name"] for c in calibration["cameras"]] == names
    report = world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/report").json()
    quality = report["quality"]
    assert report["quality"] == calibration["quality"]
    held_out = quality["held_out_3d_error"]
    assert held_out["count"] > 0.8 * FRAMES * (1 - FIT_FRACTION)
    assert held_out["mean_mm"] < 2.0 and held_out["median_mm"] <= held_out["p95_mm"] <= held_out["max_mm"]
    assert [c["name"] for c in quality["cameras"]] == names
    assert all(0 < c["rms_px"] < 2.0 and 0 < c["n_inliers"] <= c["n_correspondences"] <= FRAMES
               for c in quality["cameras"])
    assert 0 < quality["coverage"]["share"] <= 1

    # The figures belong to the stored cameras: triangulating the held-out wand with the downloaded TOML
    # against the mocap gives them again.
    toml_path = tmp_path / "calib.toml"
    toml_path.write_bytes(world.call("manager_a", "GET", f"/calibrations/{calibration['id']}/toml").content)
    wand_path = tmp_path / "wand.npz"
    wand_path.write_bytes(wand_bytes)
    recording = read_wand_npz(wand_path)
    held = np.flatnonzero(~leading_split(FRAMES, FIT_FRACTION))
    points, _ = triangulate_wand(read_calibration_toml(toml_path).subset(names), recording.centroids_px[held])
    truth = recording.mocap_at(recording.frame_times_s[held])
    valid = np.isfinite(points).all(axis=1) & np.isfinite(truth).all(axis=1)
    errors_mm = np.linalg.norm(points[valid] - truth[valid], axis=1) * 1e3
    assert errors_mm.size == held_out["count"]
    assert np.mean(errors_mm) == pytest.approx(held_out["mean_mm"], abs=1e-3)
    assert np.percentile(errors_mm, 95) == pytest.approx(held_out["p95_mm"], abs=1e-3)

    png = world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/report/camera-map.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert report["camera_map_url"].endswith(f"/api/v1/calibrations/{calibration['id']}/report/camera-map.png")
    assert Image.open(io.BytesIO(png.content)).size[0] > 300
    # Each camera's image coverage: in the report, and as a picture (not another lab's).
    assert all(0 < c["image_coverage"]["share"] <= 1 for c in quality["cameras"])
    assert report["coverage_url"].endswith(f"/calibrations/{calibration['id']}/report/coverage.png")
    coverage = world.call("clinician_a", "GET", f"/calibrations/{calibration['id']}/report/coverage.png")
    assert coverage.status_code == 200 and coverage.headers["content-type"] == "image/png"
    assert Image.open(io.BytesIO(coverage.content)).size[0] > 600
    assert_problem(world.call("manager_b", "GET", f"/calibrations/{calibration['id']}/report/coverage.png"),
                   404, "not-found")

    activated = world.call("manager_a", "POST", f"/calibrations/{calibration['id']}/activate")
    assert activated.status_code == 200 and activated.json()["status"] == "active"


def test_only_lab_managers_calibrate(world, app, settings, wand_bytes):
    rig = _rig(world, _camera_names(wand_bytes))
    assert_problem(_calibrate(world, rig["id"], wand_bytes, user="clinician_a"), 403, "forbidden")
    assert_problem(_calibrate(world, rig["id"], wand_bytes, user="manager_b"), 404, "not-found")
    with app.state.database.sessions() as db:
        assert db.scalar(select(func.count()).select_from(Job)) == 0
    assert _stored_files(settings) == []


def test_bad_uploads_store_nothing(world, app, settings, wand_bytes):
    names = _camera_names(wand_bytes)
    rig = _rig(world, names)
    corrupt = _calibrate(world, rig["id"], wand_bytes[: len(wand_bytes) // 2])
    problem = assert_problem(corrupt, 422, "calibration-failed")
    assert "wand.npz" in problem["detail"] and "not a readable .npz" in problem["detail"]
    assert "/tmp" not in problem["detail"]
    # Cameras that are not the rig's: refused at upload, naming them.
    other = _rig(world, [*names[:-1], "cam_x"], name="other")
    mismatch = assert_problem(_calibrate(world, other["id"], wand_bytes), 422, "invalid-calibration")
    assert mismatch["missing"] == ["cam_x"] and mismatch["unexpected"] == [names[-1]]
    assert_problem(_calibrate(world, rig["id"], wand_bytes, preset="nope"), 422, "invalid-config")
    both = _calibrate(world, rig["id"], wand_bytes, fit_fraction=0.5, interleave=50)
    assert_problem(both, 422, "invalid-config")
    assert_problem(_calibrate(world, rig["id"], b""), 422, "empty-body")
    with app.state.database.sessions() as db:
        assert db.scalar(select(func.count()).select_from(Job)) == 0
        assert db.scalar(select(func.count()).select_from(Calibration)) == 0
    assert _stored_files(settings) == []


def test_domain_errors_fail_the_job_with_the_problem(world, app, wand_bytes):
    # A camera that never sees the wand passes the contract but cannot be calibrated: the job fails (no
    # retry) with the core's problem naming the camera, and no calibration is stored.
    names = _camera_names(wand_bytes)
    with np.load(io.BytesIO(wand_bytes), allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["centroids_px"][:, 2] = np.nan
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    rig = _rig(world, names)
    response = _calibrate(world, rig["id"], buffer.getvalue(), interleave=50)
    assert response.status_code == 202, response.text
    finished = run_inline(app.state.database, app.state.storage, response.json()["id"])
    job = world.call("manager_a", "GET", f"/jobs/{finished.id}").json()
    assert job["status"] == "failed" and job["attempts"] == 1 and job["calibration_id"] is None
    assert job["problem"]["type"] == "calibration-failed" and job["problem"]["stage"] == "calibrate"
    assert job["problem"]["cameras"] == [names[2]] and names[2] in job["problem"]["detail"]
    with app.state.database.sessions() as db:
        assert db.scalar(select(func.count()).select_from(Calibration)) == 0
