"""``/api/v1/augmenter-models`` and ``augmenter`` in a process request: a lab's own augmenter registered beside
its detector models (validated, checksummed, lab-scoped), chosen per trial or as the lab's default, and run by
the augment stage; checkpoints of the other kind are refused both ways."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from anatomocap.core.augmenter_training.config import preset
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.db.enums import JobStatus
from anatomocap.io._files import file_sha256
from anatomocap.io.augmenter_model import MODEL_SHA256
from anatomocap.io.markers import write_markers
from anatomocap.pipeline.augmenter_training import train_files
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.test_augmentation_stage import _trial, wild_scene  # noqa: F401  (the module's scene fixture)


@pytest.fixture(scope="module")
def lab_checkpoint(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("lab-augmenter")
    walks = []
    for seed in (1, 2):
        walks.append(folder / f"walk{seed}.trc")
        write_markers(procedural_walk(300, 100.0, rng=seed), walks[-1])
    path = folder / "lab.pt"
    train_files(walks, path, preset("tiny", max_iterations=10), height_m=1.7, mass_kg=68.0, name="lab-walks")
    return path


def _register(world, path: Path, route: str, name: str = "ours", user: str = "manager_a"):
    return world.call(user, "POST", route, params={"name": name, "filename": path.name}, content=path.read_bytes(),
                      headers={"Content-Type": "application/octet-stream"})


def _process(world, app, trial, body):
    job = world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json=body)
    assert job.status_code == 202, job.text
    finished = run_inline(app.state.database, app.state.storage, job.json()["id"])
    assert finished.status is JobStatus.succeeded, finished.problem
    return world.call("clinician_a", "GET", f"/trials/{trial['id']}/report").json()["marker_set"]


def test_register_scope_and_kinds(world, lab_checkpoint, tmp_path):
    response = _register(world, lab_checkpoint, "/augmenter-models")
    assert response.status_code == 201, response.text
    model = response.json()
    assert model["kind"] == "lab-augmenter" and model["checksum"] == file_sha256(lab_checkpoint)
    assert "RASIS" in model["keypoint_names"] and model["is_default"] is False
    assert world.call("clinician_a", "GET", f"/augmenter-models/{model['id']}").json() == model
    assert world.call("clinician_a", "GET", "/augmenter-models").json()["total"] == 1
    assert world.call("clinician_a", "GET", "/detector-models").json()["total"] == 0  # not a detector
    assert_problem(world.call("clinician_a", "GET", f"/detector-models/{model['id']}"), 404, "not-found")
    assert_problem(world.call("manager_b", "GET", f"/augmenter-models/{model['id']}"), 404, "not-found")
    assert_problem(world.call("manager_b", "POST", f"/augmenter-models/{model['id']}/default"), 404, "not-found")
    assert_problem(world.call("clinician_a", "POST", f"/augmenter-models/{model['id']}/default"), 403, "forbidden")
    assert_problem(_register(world, lab_checkpoint, "/augmenter-models", "mine", "clinician_a"), 403, "forbidden")

    wrong = assert_problem(_register(world, lab_checkpoint, "/detector-models", "as detector"), 422,
                           "invalid-checkpoint")
    assert "a lab augmenter checkpoint, not a Keypoint R-CNN detector checkpoint" in wrong["detail"]
    detector = tmp_path / "detector.pt"
    torch.save({"format": "anatomocap.keypoint-rcnn", "version": 1, "model": {}}, detector)
    wrong = assert_problem(_register(world, detector, "/augmenter-models", "as augmenter"), 422, "invalid-checkpoint")
    assert "a Keypoint R-CNN detector checkpoint, not a lab augmenter checkpoint" in wrong["detail"]
    other_base = tmp_path / "other-base.pt"
    torch.save({**torch.load(lab_checkpoint, weights_only=True),
                "base": {"name": "opencap-lstm-v0.3", "sha256": "e" * 64}}, other_base)
    wrong = assert_problem(_register(world, other_base, "/augmenter-models", "other base"), 422,
                           "invalid-checkpoint")
    assert "a residual on top of opencap-lstm-v0.3 (sha256 eeeeeeeeeeee…), not of the installed" in wrong["detail"]
    assert world.call("admin", "GET", "/augmenter-models").json()["total"] == 1  # nothing else stored


def test_a_lab_augmenter_of_another_marker_set_is_refused_naming_it(world, lab_checkpoint, tmp_path):
    payload = torch.load(lab_checkpoint, weights_only=True)
    renames = {"RASIS": "RASI", "LASIS": "LASI"}                      # Plug-in Gait's names for the ASIS
    foreign = tmp_path / "plug-in-gait.pt"
    torch.save({**payload, "marker_names": [renames.get(n, n) for n in payload["marker_names"]]}, foreign)
    problem = assert_problem(_register(world, foreign, "/augmenter-models", "pig"), 422, "invalid-checkpoint")
    assert "another marker set" in problem["detail"] and "'RASI'" in problem["detail"], problem
    assert "RASIS" not in problem["detail"].split("another marker set")[1]
    wild = tmp_path / "body25.pt"
    torch.save({**payload, "keypoint_names": ["MidHip" if n == "left_hip" else n for n in payload["keypoint_names"]]},
               wild)
    problem = assert_problem(_register(world, wild, "/augmenter-models", "body25"), 422, "invalid-checkpoint")
    assert "keypoints no detector here gives: ['MidHip']" in problem["detail"], problem
    assert world.call("admin", "GET", "/augmenter-models").json()["total"] == 0   # nothing stored


def test_trials_use_the_chosen_or_the_default_lab_augmenter(world, app, lab_checkpoint, wild_scene):  # noqa: F811
    model = _register(world, lab_checkpoint, "/augmenter-models").json()
    trial = _trial(world, wild_scene, height_m=1.70, mass_kg=68.0)
    chosen = _process(world, app, trial, {"augmenter": f"model:{model['id']}"})
    assert chosen["kind"] == "augmented" and "the lab's own augmenter" in chosen["reason"]
    assert chosen["augmenter"] == {"name": "lab-walks", "sha256": model["checksum"]}
    assert chosen["sources"]["LFME"] == "augmented" and chosen["sources"]["left_knee"] == "detected"

    assert _process(world, app, trial, {"augmenter": "default"})["augmenter"]["sha256"] == MODEL_SHA256
    made = world.call("manager_a", "POST", f"/augmenter-models/{model['id']}/default")
    assert made.status_code == 200 and made.json()["is_default"] is True
    assert _process(world, app, trial, {})["augmenter"]["sha256"] == model["checksum"]
    assert _process(world, app, trial, {"augmenter": "opencap"})["augmenter"]["sha256"] == MODEL_SHA256

    assert_problem(world.call("clinician_a", "POST", f"/trials/{trial['id']}/process",
                              json={"augmenter": "model:999"}), 422, "unknown-augmenter-model")
    disabled = world.call("manager_a", "POST", f"/augmenter-models/{model['id']}/disable").json()
    assert disabled["is_default"] is False
    assert _process(world, app, trial, {})["augmenter"]["sha256"] == MODEL_SHA256
