"""``anatomocap augmenter train`` and ``anatomocap augment --model`` on files; the checkpoint file and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.augmenter_training.data import INPUT_KEYPOINTS
from anatomocap.core.errors import InvalidCheckpoint
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.wild_keypoints import wild_keypoints
from anatomocap.io._files import file_sha256
from anatomocap.io.augmenter_checkpoint import load_augmenter, load_lab_augmenter
from anatomocap.io.markers import read_markers, write_markers

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny augmenter trained by the command on two procedural walks (one held out)."""
    folder = tmp_path_factory.mktemp("lab-augmenter")
    files = []
    for seed in (1, 2):
        path = folder / f"walk{seed}.trc"
        write_markers(procedural_walk(300, 100.0, rng=seed, height_m=1.7), path)
        files.append(path)
    model = folder / "lab.pt"
    result = invoke("augmenter", "train", *files, "-o", model, "--preset", "tiny", "--iterations", "20",
                    "--height-m", "1.7", "--mass-kg", "65", "--name", "our-lab", "--gate-blocks", "4")
    assert result.exit_code == 0, result.output
    return folder, model, result.output


def test_train_writes_a_checksummed_checkpoint_and_a_loss_log(trained):
    folder, model, output = trained
    sha256 = file_sha256(model)
    meta = load_augmenter(model).meta
    corrected, zeroed = meta["corrected"], meta["training"]["gate"]["zeroed"]
    assert f"sha256 {sha256}" in output and f"{len(corrected)} markers corrected on top of opencap-lstm-v0.3" in output
    assert len(corrected) + len(zeroed) == 29 and (not zeroed or f"by the gate: {', '.join(zeroed)})" in output)
    assert "not given (OpenCap has no such marker): RTEMP, RHEAD, LHEAD, LTEMP" in output and "RCAP" in output
    loaded = load_lab_augmenter(model, sha256=sha256)
    assert loaded.name == "our-lab" and loaded.sha256 == sha256 and "RASIS" in loaded.correction.marker_names
    log = (folder / "lab.pt.losses.jsonl").read_text().splitlines()
    assert len(log) == 2 and '"holdout_error_mm"' in log[0]
    with pytest.raises(InvalidCheckpoint, match="does not match the registered"):
        load_lab_augmenter(model, sha256="0" * 64)


def test_augment_with_the_lab_model_labels_markers_with_its_name_and_checksum(trained, tmp_path):
    _, model, _ = trained
    keypoints = tmp_path / "kp.trc"
    write_markers(wild_keypoints(procedural_walk(120, 60.0, rng=3)), keypoints)
    out = tmp_path / "markers.c3d"
    result = invoke("augment", keypoints, "-o", out, "--height-m", "1.7", "--mass-kg", "65", "--model", model)
    assert result.exit_code == 0, result.output
    assert "43 augmented markers (our-lab, sha256" in result.output
    markers = read_markers(out)
    sources = markers.metadata["marker_sources"]
    assert sources["augmenter"] == {"name": "our-lab", "sha256": file_sha256(model)}
    assert sources["sources"]["RPSIS"] == "augmented" and sources["sources"]["left_knee"] == "detected"
    assert np.isfinite(markers.marker("RFLE")).all()


def test_a_checkpoint_of_another_kind_is_refused_by_name(trained, tmp_path):
    _, _, _ = trained
    keypoints = tmp_path / "kp.trc"
    write_markers(wild_keypoints(procedural_walk(60, 60.0, rng=3)), keypoints)
    detector = tmp_path / "detector.pt"
    torch.save({"format": "anatomocap.keypoint-rcnn", "version": 1, "model": {}}, detector)
    for wrong, message in ((detector, "a Keypoint R-CNN detector checkpoint, not a lab augmenter checkpoint"),
                           (keypoints, "not a checkpoint file")):
        result = invoke("augment", keypoints, "-o", tmp_path / "out.trc", "--height-m", "1.7", "--mass-kg", "65",
                        "--model", wrong)
        assert result.exit_code == 2 and f"error [invalid-checkpoint]: {wrong.name}: {message}" in result.output
    assert not (tmp_path / "out.trc").exists()


def test_a_checkpoint_keeps_the_keypoint_smoothing_and_segment_frames_it_was_trained_with(trained, tmp_path):
    _, model, _ = trained
    payload = torch.load(model, weights_only=True)
    stored = payload["config"]
    assert stored["augmentation"]["smoothed"] is True and stored["segment_frames"] == "elbow-plane"
    # written before the parameters existed: trained on unsmoothed copies, offsets in the trunk-x frames
    old_config = {k: v for k, v in payload["config"].items() if k != "segment_frames"}
    old_config["augmentation"] = {k: v for k, v in old_config["augmentation"].items() if k != "smoothed"}
    old = tmp_path / "old.pt"
    torch.save({**payload, "config": old_config}, old)
    loaded = load_augmenter(old)
    assert loaded.config.augmentation.smoothed is False and loaded.config.segment_frames == "trunk-x"
    assert loaded.correction.frames == "trunk-x"
    keypoints = wild_keypoints(procedural_walk(60, 60.0, rng=3)).select(INPUT_KEYPOINTS)
    assert load_lab_augmenter(old).augment(keypoints, 1.7, 65.0).details["segment_frames"] == "trunk-x"
    # a new one is applied in the frames it stores, never in others
    augmenter = load_lab_augmenter(model)
    assert augmenter.correction.frames == "elbow-plane"
    assert augmenter.augment(keypoints, 1.7, 65.0).details["segment_frames"] == "elbow-plane"
    bad = tmp_path / "bad.pt"
    torch.save({**payload, "config": {**payload["config"], "segment_frames": "isb"}}, bad)
    with pytest.raises(InvalidCheckpoint, match="bad.pt: the lab augmenter's members do not fit"):
        load_augmenter(bad)


@pytest.mark.parametrize(("change", "message"), [
    ({"base": {"name": "opencap-lstm-v0.3", "sha256": "f" * 64}},
     "a residual on top of opencap-lstm-v0.3 (sha256 ffffffffffff…), not of the installed opencap-lstm-v0.3"),
    ({"marker_names": ["RHEAD"], "offsets_m": torch.zeros(1, 3, dtype=torch.float64)},
     "no segment carries: ['RHEAD']"),
    ({"version": 1}, "checkpoint version 1 is not 2"),
])
def test_a_residual_of_another_base_marker_set_or_version_is_refused(trained, tmp_path, change, message):
    _, model, _ = trained
    payload = torch.load(model, weights_only=True)
    edited = tmp_path / "edited.pt"
    torch.save({**payload, **change}, edited)
    keypoints = tmp_path / "kp.trc"
    write_markers(wild_keypoints(procedural_walk(60, 60.0, rng=3)), keypoints)
    result = invoke("augment", keypoints, "-o", tmp_path / "out.trc", "--height-m", "1.7", "--mass-kg", "65",
                    "--model", edited)
    assert result.exit_code == 2 and "error [invalid-checkpoint]: edited.pt: " in result.output
    assert message in result.output and not (tmp_path / "out.trc").exists()


def test_too_little_data_and_missing_markers_fail_cleanly(tmp_path):
    short = tmp_path / "short.trc"
    write_markers(procedural_walk(12, 100.0, rng=1), short)
    result = invoke("augmenter", "train", short, "-o", tmp_path / "a.pt", "--preset", "tiny", "--height-m", "1.7")
    assert result.exit_code == 2 and "error [invalid-dataset]: too little training data" in result.output
    assert "at least 20 frames" in result.output and not (tmp_path / "a.pt").exists()


def test_real_recording_without_medial_markers_is_named(shared_data, tmp_path):
    result = invoke("augmenter", "train", shared_data / "mocap" / "pig-stairs-movement.c3d", "-o", tmp_path / "a.pt",
                    "--preset", "tiny", "--height-m", "1.75")
    assert result.exit_code == 2 and "error [unknown-markers]: pig-stairs-movement.c3d: the recording lacks the " \
        "markers ['LFME'" in result.output
