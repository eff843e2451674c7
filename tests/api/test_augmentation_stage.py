"""The augment stage in the service: wild keypoints of a simulated MediaPipe-like detector become labelled
anatomical markers after triangulation; the report and results say what the markers are (``marker_set``);
missing height or mass is explained (auto) or refused (augment: yes)."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.detection.mediapipe_pose import MEDIAPIPE_KEYPOINTS
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.synthetic.corruption import CorruptionModel
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.rig import fit_ring_rig
from anatomocap.core.synthetic.wild_keypoints import simulate_wild_scene
from anatomocap.db.enums import JobStatus
from anatomocap.io.augmenter_model import MODEL_SHA256
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.trc import parse_trc
from anatomocap.pipeline.simulate import write_scene
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.trial_files import Scene, make_trial, upload_inputs


@pytest.fixture(scope="module")
def wild_scene(tmp_path_factory) -> Scene:
    walk = procedural_walk(300, 200.0, rng=5)
    rig = fit_ring_rig(walk.points, n_cameras=4)
    wild = simulate_wild_scene(walk, rig, CorruptionModel.default(), 5, frame_rate=60.0,
                               keypoints=MEDIAPIPE_KEYPOINTS)
    files = write_scene(wild.scene, tmp_path_factory.mktemp("wild"), {"source": "procedural", "wild": True})
    return Scene(wild.scene.rig, files, wild.scene.detections.n_frames)


def _trial(world, scene, ground_truth=True, **measurements) -> dict:
    trial = make_trial(world, scene)
    subject = world.call("manager_a", "GET", "/subjects").json()["items"][0]
    if measurements:
        patched = world.call("manager_a", "PATCH", f"/subjects/{subject['id']}", json=measurements)
        assert patched.status_code == 200, patched.text
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=ground_truth)
    return trial


def _process(world, app, trial, body=None):
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json=body)
    assert job.status_code == 202, job.text
    finished = run_inline(app.state.database, app.state.storage, job.json()["id"])
    assert finished.status is JobStatus.succeeded, finished.problem
    return world.call("clinician_a", "GET", f"/trials/{trial['id']}/report").json()


def test_wild_keypoints_become_labelled_anatomical_markers(world, app, wild_scene):
    trial = _trial(world, wild_scene, height_m=1.70, mass_kg=68.0)
    report = _process(world, app, trial)
    marker_set = report["marker_set"]
    assert marker_set["kind"] == "augmented" and marker_set["detector"] == "uploaded"
    assert marker_set["augmenter"] == {"name": "opencap-lstm-v0.3", "sha256": MODEL_SHA256}
    assert marker_set["sources"]["RASIS"] == "augmented" and marker_set["sources"]["left_knee"] == "detected"
    results = world.call("clinician_a", "GET", f"/trials/{trial['id']}/results").json()
    assert results["marker_set"] == marker_set
    # validation trial: the augmented markers are measured against the simulated subject's true markers
    errors = report["markers"]["per_marker"]
    print({name: round(errors[name]["mean_mm"], 1) for name in ("RASIS", "LPSIS", "RFLE", "LFAL", "C7")})
    assert errors["RASIS"]["mean_mm"] < 80.0 and errors["LFAL"]["mean_mm"] < 80.0
    trc = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "trc"})
    markers = parse_trc(trc.text)
    assert markers.metadata["marker_sources"]["sources"]["LPSIS"] == "augmented"
    assert "AUGMENTER=opencap-lstm-v0.3@" in trc.text.splitlines()[0]
    centres = parse_trc(world.call("clinician_a", "GET", f"/trials/{trial['id']}/joint-centres",
                                   params={"format": "trc"}).text)
    assert np.isfinite(centres.marker("RHJC")).mean() > 0.9
    # the default triangulation, temporal, is what the augmenter was fed: the detected keypoints kept beside
    # the augmented markers are the temporal reconstruction's, not the strategic one's
    document = world.call("clinician_a", "GET", f"/trials/{trial['id']}/markers", params={"format": "json"}).json()
    assert document["metadata"]["method"] == "temporal"
    detections = read_detections(wild_scene.files.detections)
    k = document["names"].index("left_knee")
    served = np.array([[np.nan] * 3 if p[k] is None else p[k] for p in document["positions_mm"]])
    for method, agrees in (("temporal", True), ("strategic", False)):
        knee = reconstruct(wild_scene.rig, detections, method).markers.marker("left_knee") * 1e3
        assert np.allclose(served, knee, atol=0.01, equal_nan=True) is agrees, method


def test_missing_height_or_mass_is_explained_or_refused(world, app, wild_scene):
    trial = _trial(world, wild_scene, ground_truth=False, height_m=1.70)  # wild keypoints have no ground truth
    refused = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={"augment": "yes"})
    problem = assert_problem(refused, 422, "invalid-subject")
    assert problem["missing"] == ["mass_kg"] and "the subject's mass (kg)" in problem["detail"]
    assert "/subjects" not in problem["detail"]
    assert world.call("clinician_a", "GET", "/jobs", params={"trial_id": trial["id"]}).json()["total"] == 0
    report = _process(world, app, trial)
    assert report["marker_set"]["kind"] == "wild" and "mass_kg" in report["marker_set"]["reason"]
    assert set(report["marker_set"]["sources"].values()) == {"detected"}


def test_anatomical_detections_are_not_augmented(world, app, scene):
    trial = _trial(world, scene, height_m=1.70, mass_kg=68.0)
    report = _process(world, app, trial)
    assert report["marker_set"]["kind"] == "anatomical" and report["marker_set"]["augmenter"] is None
    assert "RASIS" in report["marker_set"]["sources"]
