"""``anatomocap dataset build`` on a SIMULATED trial (real mocap, rendered videos with marker blobs): labels match
the projection, the stored images hold no marker blob, and bad input fails with one clear line and leaves
nothing behind."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.calibration.blobs import NO_BLOB, SEVERAL_BLOBS, BlobConfig, find_blob
from anatomocap.core.dataset.labels import keypoints67_world, project_keypoints
from anatomocap.core.markerset import KEYPOINTS67
from tests.core.dataset.scenes import walking, write_video
from tests.core.dataset.trial_folder import make_trial

runner = CliRunner()
BLOBS = BlobConfig(threshold=200, min_area_px=2, max_area_px=10_000, mask_dilation_px=0)


def _run(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def trial(shared_data, tmp_path_factory):
    return make_trial(tmp_path_factory.mktemp("trial"), shared_data)


def test_build_writes_coco_labels_at_the_projection_and_removes_the_markers(trial, shared_data, tmp_path):
    output = tmp_path / "dataset"
    result = _run(*trial.build_args(output))
    assert result.exit_code == 0, result.output
    assert "SIMULATED" in result.output
    document = json.loads((output / "annotations.json").read_text())
    assert document["info"]["simulated"] is True
    assert len(document["images"]) == len(trial.frames) * len(trial.rig)
    markers, _ = walking(shared_data)
    points = keypoints67_world(markers).points
    by_id = {image["id"]: image for image in document["images"]}
    for annotation in document["annotations"]:
        image = by_id[annotation["image_id"]]
        camera = trial.rig[image["camera"]]
        expected, _ = project_keypoints(points[trial.frames[image["frame"]]][None], camera)
        triplets = np.array(annotation["keypoints"]).reshape(67, 3)
        labelled = triplets[:, 2] > 0
        assert labelled[KEYPOINTS67.index("left_knee")] and not labelled[KEYPOINTS67.index("nose")]
        assert np.abs(triplets[labelled, :2] - expected[0][labelled]).max() < 1e-2      # stored to 0.001 px
        x, y, w, h = annotation["bbox"]
        assert (triplets[labelled, 0] >= x).all() and (triplets[labelled, 0] <= x + w).all()
        stored = cv2.imread(str(output / "images" / image["file_name"]))
        assert find_blob(stored, np.zeros(stored.shape[:2], bool), BLOBS)[1] == NO_BLOB
    raw = cv2.VideoCapture(str(trial.videos[0]))
    ok, frame = raw.read()
    raw.release()
    assert ok and find_blob(frame, np.zeros(frame.shape[:2], bool), BLOBS)[1] == SEVERAL_BLOBS


def _fails(args, expected_type: str, output: Path, match: str):
    result = _run(*args)
    assert result.exit_code == 2, result.output
    assert f"error [{expected_type}]" in result.output and match in result.output, result.output
    assert not output.exists()
    assert not [p for p in output.parent.iterdir() if p.name.startswith(f".{output.name}.")]


def test_bad_input_is_a_clear_error_and_nothing_is_written(trial, tmp_path):
    output = tmp_path / "out" / "dataset"
    args = trial.build_args(output)
    calibration = args.index("--calibration") + 1
    _fails(args[:calibration] + [str(tmp_path / "missing.toml")] + args[calibration + 1:], "invalid-dataset",
           output, "no calibration")
    _fails(args + ["--marker-set", "vicon-unknown"], "unknown-markers", output, "vicon-unknown")
    _fails(args + ["--require", "RASIS,RCAP,LHMC2"], "invalid-dataset", output, "RCAP")
    _fails(args + ["--time-offset-s", "100"], "invalid-dataset", output, "lies within the mocap")
    _fails(args + ["--people-detector", "mediapipe"], "invalid-config", output, "rcnn:PATH")
    short = tmp_path / "short"
    short.mkdir()
    cap = cv2.VideoCapture(str(trial.videos[1]))
    frames = [cv2.cvtColor(cap.read()[1], cv2.COLOR_BGR2RGB) for _ in range(len(trial.frames) - 1)]
    cap.release()
    write_video(short / trial.videos[1].name, frames, trial.frame_rate)
    videos = [str(trial.videos[0]), str(short / trial.videos[1].name), *map(str, trial.videos[2:])]
    first_video = args.index(str(trial.videos[0]))
    mismatched = args[:first_video] + videos + args[first_video + len(trial.videos):]
    _fails(mismatched, "invalid-video", output, "different frame counts")
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "keep.txt").write_text("mine")
    result = _run(*trial.build_args(existing))
    assert result.exit_code == 2 and "already exists" in result.output
    assert [p.name for p in existing.iterdir()] == ["keep.txt"]
    shutil.rmtree(short)
