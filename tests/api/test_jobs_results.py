"""Results of a processed trial: markers and joint centres in every format (checked against each other and
against the pipeline run on the same files), the report and its plots, 404 problems, invalidation when an
input is replaced, and repeated jobs that reuse the stored outputs."""

from __future__ import annotations

import hashlib

import numpy as np
from sqlalchemy import select

from anatomocap.api.schemas.documents import TrialReportDocument
from anatomocap.core.detections import Detections
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.triangulation import TemporalConfig
from anatomocap.db.enums import JobStatus
from anatomocap.db.models import Artifact, Job
from anatomocap.io.c3d import read_c3d
from anatomocap.io.calibration import read_calibration
from anatomocap.io.csv_markers import parse_markers_csv
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.io.markers_f32 import read_markers_f32
from anatomocap.io.trc import parse_trc
from anatomocap.pipeline.triangulate import triangulate_files
from anatomocap.services.runner import run_inline
from tests.api.conftest import API, assert_problem
from tests.api.test_documents import assert_describes
from tests.api.test_uploads import stored_files
from tests.api.trial_files import make_trial, put_file, upload_inputs


def _processed(world, app, scene, body=None):
    trial = make_trial(world, scene)
    upload_inputs(world, "clinician_a", trial["id"], scene)
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json=body).json()
    finished = run_inline(app.state.database, app.state.storage, job["id"])
    assert finished.status is JobStatus.succeeded, finished.problem
    return trial, job


def _points_mm(document: dict) -> np.ndarray:
    return np.array(
        [[p if p is not None else [np.nan] * 3 for p in frame] for frame in document["positions_mm"]]
    )


def test_markers_in_every_format_agree_with_the_pipeline(world, app, scene, tmp_path):
    trial, job = _processed(world, app, scene)
    reference, _ = triangulate_files(scene.files.calibration, scene.files.detections, tmp_path / "ref.trc")
    expected_mm = reference.markers.points * 1e3
    base = f"/trials/{trial['id']}/markers"
    got = {
        fmt: world.call("clinician_a", "GET", base, params={"format": fmt})
        for fmt in ("json", "f32", "trc", "c3d", "csv")
    }
    for fmt, content_type in (
        ("json", "application/json"),
        ("f32", "application/octet-stream"),
        ("trc", "text/plain"),
        ("c3d", "application/octet-stream"),
        ("csv", "text/csv"),
    ):
        assert got[fmt].status_code == 200, got[fmt].text
        assert got[fmt].headers["content-type"].startswith(content_type)
        assert (
            got[fmt].headers["content-disposition"]
            == f'attachment; filename="trial-{trial["id"]}-markers.{fmt}"'
        )
    document = got["json"].json()
    assert document["format"] == "anatomocap-markers" and document["names"] == list(reference.markers.names)
    np.testing.assert_allclose(_points_mm(document), expected_mm, atol=1e-6)
    np.testing.assert_array_equal(np.array(document["ray_count"]), reference.result.ray_count)
    binary = read_markers_f32(got["f32"].content)
    assert binary.trajectories.names == reference.markers.names
    np.testing.assert_allclose(binary.trajectories.points * 1e3, expected_mm, rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(binary.trajectories.time_s, document["time_s"], atol=1e-9)
    np.testing.assert_array_equal(binary.ray_count, reference.result.ray_count)
    np.testing.assert_allclose(binary.max_ray_distance_m * 1e3,
                               np.array(document["max_ray_distance_mm"], dtype=float), rtol=1e-6, atol=1e-4)
    trc = parse_trc(got["trc"].text)
    np.testing.assert_allclose(trc.points * 1e3, expected_mm, atol=1e-4)
    (tmp_path / "got.c3d").write_bytes(got["c3d"].content)
    np.testing.assert_allclose(read_c3d(tmp_path / "got.c3d").points * 1e3, expected_mm, atol=1e-3)
    csv = parse_markers_csv(got["csv"].text)
    np.testing.assert_allclose(csv.trajectories.points * 1e3, expected_mm, atol=1e-6)
    np.testing.assert_array_equal(csv.ray_count, reference.result.ray_count)
    assert_problem(world.call("clinician_a", "GET", base, params={"format": "xlsx"}), 422, "validation-error")

    centres = world.call(
        "clinician_a", "GET", f"/trials/{trial['id']}/joint-centres", params={"format": "trc"}
    )
    assert centres.status_code == 200 and centres.headers["content-disposition"].endswith(
        'joint-centres.trc"'
    )
    centres_json = world.call("clinician_a", "GET", f"/trials/{trial['id']}/joint-centres").json()
    np.testing.assert_allclose(parse_trc(centres.text).points * 1e3, _points_mm(centres_json), atol=1e-4)
    assert len(centres_json["names"]) == 12 and "RHJC" in centres_json["names"]


def test_the_review_f32_comes_from_the_stage_when_the_export_wrote_none(world, app, scene, tmp_path):
    """A job asked for TRC only (or one from before the f32 format) still serves the review's f32 document,
    made from the triangulation's stored CSV: the pipeline's markers and ray counts, the joint centres' TRC."""
    trial, _ = _processed(world, app, scene, body={"export_formats": ["trc"]})
    summary = world.call("clinician_a", "GET", f"/trials/{trial['id']}/results").json()
    assert "markers_f32" not in {o["kind"] for o in summary["outputs"]}
    assert_problem(world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "json"}),
                   404, "result-not-produced")
    made = {}
    for kind in ("markers", "joint-centres"):
        answer = world.call("clinician_a", "GET", f"/trials/{trial['id']}/{kind}", params={"format": "f32"})
        assert answer.status_code == 200, answer.text
        assert answer.headers["content-type"].startswith("application/octet-stream")
        assert answer.headers["content-disposition"] == f'attachment; filename="trial-{trial["id"]}-{kind}.f32"'
        made[kind] = read_markers_f32(answer.content)
    reference, _ = triangulate_files(scene.files.calibration, scene.files.detections, tmp_path / "ref.trc")
    assert made["markers"].trajectories.names == reference.markers.names
    np.testing.assert_allclose(made["markers"].trajectories.points * 1e3, reference.markers.points * 1e3,
                               rtol=1e-6, atol=1e-3)
    np.testing.assert_array_equal(made["markers"].ray_count, reference.result.ray_count)
    trc = parse_trc(world.call("clinician_a", "GET", f"/trials/{trial['id']}/joint-centres",
                               params={"format": "trc"}).text)
    np.testing.assert_allclose(made["joint-centres"].trajectories.points * 1e3, trc.points * 1e3, atol=1e-3)
    assert_problem(world.call("clinician_b", "GET", f"/trials/{trial['id']}/markers", params={"format": "f32"}),
                   404, "not-found")


def test_report_plots_and_summary(world, app, scene):
    trial, job = _processed(world, app, scene)
    report = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report")
    assert report.status_code == 200 and report.headers["content-type"].startswith("application/json")
    document = report.json()
    assert document["simulated"] is True and document["n_frames"] == scene.n_frames
    assert document["markers"]["overall"]["mean_mm"] < 30 and 0 < document["markers"]["overall"]["auc"] <= 1
    assert document["joint_centres"] is not None and document["triangulation_quality"] is not None
    assert document["config"]["triangulation"] == job["config"]["triangulation"]
    assert_describes(TrialReportDocument, document)
    plots = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots").json()
    assert {"accuracy_profile", "marker_errors"} <= set(plots)
    for name in plots:
        png = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots/{name}")
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        assert png.content.startswith(b"\x89PNG\r\n\x1a\n")
    assert_problem(
        world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots/..%2Fmarkers"), 404, "not-found"
    )
    assert_problem(
        world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots/markers"), 404, "not-found"
    )
    summary = world.call("clinician_a", "GET", f"/trials/{trial['id']}/results").json()
    assert summary["job_id"] == job["id"] and summary["simulated"] is True and summary["plots"] == plots
    assert {"markers_trc", "joint_centres_c3d", "report"} <= {o["kind"] for o in summary["outputs"]}
    assert summary["result_jobs"] == {"markers": job["id"], "joint_centres": job["id"], "report": job["id"]}
    for user in ("clinician_b", "manager_b"):
        for path in ("markers", "markers?format=f32", "joint-centres", "report", "report/plots", "results"):
            assert_problem(world.call(user, "GET", f"/trials/{trial['id']}/{path}"), 404, "not-found")
    assert_problem(world.client.get(f"{API}/trials/{trial['id']}/markers", params={"format": "f32"}), 401,
                   "not-authenticated")
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "processed"


def test_no_results_before_processing_or_for_stages_not_run(world, app, scene):
    trial = make_trial(world, scene)
    for path in ("markers", "joint-centres", "report", "report/plots", "results"):
        problem = assert_problem(
            world.call("clinician_a", "GET", f"/trials/{trial['id']}/{path}"), 404, "not-processed"
        )
        # A sentence a clinician can act on, without a route in it (issue #30); scripts have trial_id.
        assert problem["detail"] == (f"trial {trial['id']} has not been processed yet: process it on its page "
                                     "and wait until the processing has finished")
        assert problem["trial_id"] == trial["id"]
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    job = world.call(
        "clinician_a",
        "POST",
        f"/trials/{trial['id']}/process",
        json={"stages": ["export"], "export_formats": ["trc"]},
    ).json()
    assert job["stages"] == ["detect", "triangulate", "export"]
    run_inline(app.state.database, app.state.storage, job["id"])
    assert (
        world.call(
            "clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "trc"}
        ).status_code
        == 200
    )
    for path, params in (
        ("markers", {"format": "c3d"}),
        ("joint-centres", {"format": "trc"}),
        ("report", {}),
    ):
        problem = assert_problem(
            world.call("clinician_a", "GET", f"/trials/{trial['id']}/{path}", params=params),
            404,
            "result-not-produced",
        )
        assert problem["job_id"] == job["id"]


def test_a_later_job_of_other_stages_does_not_hide_what_an_earlier_job_made(world, app, scene):
    """Each result comes from the latest succeeded job that produced it: after a full job, a job that only
    exports TRC (as a kinematics-only job skips the report) serves its own markers, and the report, its plots
    and the joint centres of the earlier job still answer; what no job made is still result-not-produced."""
    trial, first = _processed(world, app, scene)
    plots = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots").json()
    assert plots
    later = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process",
                       json={"stages": ["export"], "export_formats": ["trc"]}).json()
    assert run_inline(app.state.database, app.state.storage, later["id"]).status is JobStatus.succeeded
    listed = world.call("clinician_a", "GET", f"/trials/{trial['id']}/results").json()
    assert listed["job_id"] == later["id"]
    # which job each result is served from, for the review to say
    assert listed["result_jobs"] == {"markers": later["id"], "joint_centres": first["id"], "report": first["id"]}

    with app.state.database.sessions() as db:
        outputs = {job_id: db.get(Job, job_id).outputs for job_id in (first["id"], later["id"])}
    assert "report" not in outputs[later["id"]] and "markers_trc" in outputs[later["id"]]
    report = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report")
    assert report.status_code == 200, report.text
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots").json() == plots
    plot = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report/plots/{plots[0]}")
    assert plot.status_code == 200 and plot.headers["content-type"] == "image/png"
    centres = world.call("clinician_a", "GET", f"/trials/{trial['id']}/joint-centres")
    assert centres.status_code == 200, centres.text
    with app.state.database.sessions() as db:
        later_trc = db.get(Artifact, outputs[later["id"]]["markers_trc"])
        first_trc = db.get(Artifact, outputs[first["id"]]["markers_trc"])
    markers = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "trc"})
    assert markers.status_code == 200 and later_trc.checksum == first_trc.checksum
    assert hashlib.sha256(markers.content).hexdigest() == later_trc.checksum
    f32 = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "f32"})
    assert f32.status_code == 200, f32.text
    problem = assert_problem(world.call("clinician_a", "GET", f"/trials/{trial['id']}/kinematics"), 404,
                             "result-not-produced")
    assert problem["job_id"] == later["id"]


def test_replacing_an_input_invalidates_what_was_derived_from_it(world, app, scene, storage, tmp_path):
    trial, job = _processed(world, app, scene)
    with app.state.database.sessions() as db:
        derived = db.scalars(
            select(Artifact).where(Artifact.trial_id == trial["id"], Artifact.stage != "upload")
        ).all()
    report_files = {a.path for a in derived if a.stage == "report"}
    assert report_files and all(storage.exists(a.path) for a in derived)
    response = put_file(
        world,
        "clinician_a",
        trial["id"],
        "ground-truth",
        scene.files.ground_truth.read_bytes(),
        "text/plain",
        format="trc",
    )
    assert response.status_code == 200
    assert_problem(
        world.call("clinician_a", "GET", f"/trials/{trial['id']}/report"), 404, "results-invalidated"
    )
    assert not any(storage.exists(path) for path in report_files)
    assert world.call("clinician_a", "GET", f"/trials/{trial['id']}").json()["status"] == "ready"

    good = read_detections(scene.files.detections)
    fewer = Detections(
        good.keypoints[:3], good.camera_names[:3], good.keypoint_names, good.frame_rate, good.metadata
    )
    write_detections(fewer, tmp_path / "three-cameras.npz")
    assert (
        put_file(
            world,
            "clinician_a",
            trial["id"],
            "detections",
            (tmp_path / "three-cameras.npz").read_bytes(),
            "application/octet-stream",
        ).status_code
        == 200
    )
    problem = assert_problem(
        world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers"), 404, "results-invalidated"
    )
    assert problem["job_id"] == job["id"]
    with app.state.database.sessions() as db:
        kept = {a.path for a in db.scalars(select(Artifact).where(Artifact.trial_id == trial["id"]))}
    assert len(kept) == 2 and stored_files(storage) == sorted(kept)

    second = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process").json()
    assert (
        second["config"]["inputs"]["detections"]["checksum"]
        != job["config"]["inputs"]["detections"]["checksum"]
    )
    assert run_inline(app.state.database, app.state.storage, second["id"]).status is JobStatus.succeeded
    markers = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers").json()
    assert markers["metadata"]["method"] == "temporal"
    assert np.array(markers["ray_count"]).max() == 3


def test_a_repeated_job_reuses_the_stored_outputs(world, app, scene):
    trial, first = _processed(world, app, scene)
    before = world.call("clinician_a", "GET", f"/jobs/{first['id']}").json()
    second = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process").json()
    assert second["id"] != first["id"]
    run_inline(app.state.database, app.state.storage, second["id"])
    with app.state.database.sessions() as db:
        outputs = [db.get_one(Job, job_id).outputs for job_id in (first["id"], second["id"])]
    assert outputs[0] == outputs[1] and len(outputs[0]) > 10
    after = world.call("clinician_a", "GET", f"/jobs/{second['id']}").json()
    assert after["status"] == "succeeded" and sum(after["timings"].values()) < sum(before["timings"].values())
    weighted = world.call(
        "clinician_a", "POST", f"/trials/{trial['id']}/process", json={"method": "weighted"}
    ).json()
    run_inline(app.state.database, app.state.storage, weighted["id"])
    report = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report").json()
    assert report["method"]["name"] == "weighted" and report["config"]["method"] == "weighted"


def test_a_calibrations_coverage_and_exposure_offsets_reach_the_trial(world, app, scene, tmp_path):
    """An uploaded calibration whose metadata says its first camera's points covered only the left half of
    the image, with fitted exposure offsets: the processed trial's report flags the points seen there, and
    the markers' time stamps are at the rig's mean exposure time."""
    from anatomocap.core.calibration.coverage import coverage_metadata, image_coverage
    from anatomocap.io.calibration_toml import read_calibration_toml, write_calibration_toml

    rig = read_calibration_toml(scene.files.calibration)
    width, height = rig.cameras[0].size_px
    grid = np.stack(np.meshgrid(np.arange(0, width, 20.0), np.arange(0, height, 20.0)), -1).reshape(-1, 2)
    coverages = [image_coverage(c.name, c.size_px, grid[grid[:, 0] < width / 2] if i == 0 else grid)
                 for i, c in enumerate(rig)]
    offsets = {c.name: 0.002 * (i % 2) for i, c in enumerate(rig)}
    path = tmp_path / "calibration.toml"
    write_calibration_toml(rig, path, {"image_coverage": coverage_metadata(coverages), "time_offsets_s": offsets})
    trial = make_trial(world, scene, calibration_toml=path.read_bytes())
    upload_inputs(world, "clinician_a", trial["id"], scene)
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process").json()
    assert run_inline(app.state.database, app.state.storage, job["id"]).status is JobStatus.succeeded

    calibration = world.call("clinician_a", "GET", f"/calibrations/{trial['calibration_id']}/report").json()
    assert calibration["coverage_url"] is not None
    assert calibration["quality"]["cameras"][0]["image_coverage"]["share"] == 0.5
    document = world.call("clinician_a", "GET", f"/trials/{trial['id']}/report").json()
    assert_describes(TrialReportDocument, document)
    report = document["calibration_coverage"]
    reference, _ = triangulate_files(path, scene.files.detections, tmp_path / "ref.csv",
                                     diagnostics_path=tmp_path / "diag.npz")
    with np.load(tmp_path / "diag.npz") as diagnostics:
        flagged = diagnostics["uncovered"] & np.isfinite(reference.markers.points).all(axis=-1)
    assert report["n_uncovered"] == int(flagged.sum()) > 0 and 0 < report["share_uncovered"] < 1
    name = reference.markers.names[int(np.argmax(flagged.sum(axis=0)))]
    k = reference.markers.names.index(name)
    frames = [f for first, last in report["uncovered_frames"][name] for f in range(first, last + 1)]
    assert frames == np.flatnonzero(flagged[:, k]).tolist()
    markers = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "json"}).json()
    mean_offset = np.mean(list(offsets.values()))
    np.testing.assert_allclose(markers["time_s"], np.arange(scene.n_frames) / markers["frame_rate"] + mean_offset,
                               atol=1e-6)
def test_the_temporal_method_runs_in_the_service_and_records_its_parameters(world, app, scene, tmp_path):
    trial, job = _processed(world, app, scene, {"method": "temporal", "temporal": {"cutoff_hz": 6.0}})
    config = world.call("clinician_a", "GET", f"/jobs/{job['id']}").json()["config"]
    assert config["method"] == "temporal"
    assert config["temporal"]["cutoff_hz"] == 6.0 and config["temporal"]["gate_rad"] == 0.01
    expected = reconstruct(read_calibration(scene.files.calibration), read_detections(scene.files.detections),
                           "temporal", temporal=TemporalConfig(cutoff_hz=6.0))
    markers = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers").json()
    assert markers["metadata"]["method"] == "temporal"
    np.testing.assert_allclose(_points_mm(markers), expected.markers.points * 1e3, atol=1e-6)
    np.testing.assert_array_equal(np.array(markers["ray_count"]), expected.result.ray_count)
    wrong = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process",
                       json={"method": "strategic", "temporal": {"cutoff_hz": 6.0}})
    assert wrong.status_code == 422 and "temporal" in wrong.text
