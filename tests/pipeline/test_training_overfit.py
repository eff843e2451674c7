"""A tiny CPU training run on SIMULATED frames (real RRIS walking mocap seen by two virtual 128×160 cameras,
drawn marker blobs removed by the dataset build): the loss falls, the model's keypoints on those images land
within a few pixels of the labels, the checkpoint loads in the detection backend and runs in ``anatomocap
detect``; and a run stopped half-way resumes from its checkpoint."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.detection.keypoint_rcnn import predict_people
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.core.training.config import SMALL
from anatomocap.io.coco_dataset import read_dataset, read_loss_log
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.keypoint_checkpoint import load_checkpoint
from anatomocap.pipeline.training import train_files
from tests.core.dataset.trial_folder import make_trial

runner = CliRunner()
#: "Within a few pixels" at the images' own resolution (128 × 160 px; the subject's box is ~60 × 150 px).
PIXEL_LIMIT = 4.0


def _run(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def dataset(shared_data: Path, tmp_path_factory) -> tuple[Path, object]:
    folder = tmp_path_factory.mktemp("overfit")
    trial = make_trial(folder / "trial", shared_data, n_cameras=2, count=3, size_px=(128, 160), focal_px=130.0,
                       margin_px=6.0)
    result = _run(*trial.build_args(folder / "dataset"))
    assert result.exit_code == 0, result.output
    return folder / "dataset", trial


@pytest.mark.slow
def test_tiny_training_overfits_and_the_checkpoint_runs_in_detect(dataset, tmp_path):
    dataset_dir, trial = dataset
    checkpoint = tmp_path / "model.pt"
    result = _run("train", dataset_dir, "-o", checkpoint, "--preset", "small", "--threads", "2")
    assert result.exit_code == 0, result.output
    records = read_loss_log(f"{checkpoint}.losses.jsonl")
    assert [r["iteration"] for r in records] == list(range(1, SMALL.iterations + 1))
    first = np.mean([r["loss_keypoint"] for r in records[:10]])
    last = np.mean([r["loss_keypoint"] for r in records[-10:]])
    print(f"keypoint loss {first:.3f} (first 10) -> {last:.3f} (last 10); total "
          f"{np.mean([r['loss'] for r in records[:10]]):.3f} -> {np.mean([r['loss'] for r in records[-10:]]):.3f}")
    assert last < 0.5 * first

    loaded = load_checkpoint(checkpoint, keypoint_names=KEYPOINTS67)
    assert loaded.meta["preset"] == "small" and loaded.meta["simulated"] is True
    model = loaded.model
    # The loaded model runs at the scale it was trained at (the images' own), in detect too.
    assert model.transform.min_size == (loaded.meta["input_min_size_px"],)
    assert model.transform.max_size == loaded.meta["input_max_size_px"]
    source, _ = read_dataset(dataset_dir)
    errors = []
    with torch.no_grad():
        for record in source.records:
            people = predict_people(model, [source.load(record)])[0]
            assert len(people.scores) > 0, record.file_name
            labels = record.annotations[0].keypoints
            labelled = labels[:, 2] > 0
            errors.extend(np.linalg.norm(people.keypoints[0][labelled, :2] - labels[labelled, :2], axis=1))
    errors = np.array(errors)
    print(f"pixel error over {errors.size} labelled keypoints: median {np.median(errors):.2f}, mean "
          f"{errors.mean():.2f}, p90 {np.percentile(errors, 90):.2f} px")
    assert np.median(errors) < PIXEL_LIMIT

    output = tmp_path / "detections.npz"
    result = _run("detect", *trial.videos, "--calibration", trial.calibration, "-o", output, "--detector",
                  f"rcnn:{checkpoint}", "--workers", "1")
    assert result.exit_code == 0, result.output
    detections = read_detections(output)
    assert tuple(detections.keypoint_names) == KEYPOINTS67
    assert detections.keypoints.shape == (len(trial.rig), len(trial.frames), 67, 3)
    (tmp_path / "summary.json").write_text(json.dumps({"errors_px": errors.tolist()}))


@pytest.mark.slow
def test_a_stopped_run_resumes_from_its_checkpoint(dataset, tmp_path):
    dataset_dir, _ = dataset
    config = SMALL.with_overrides(iterations=4, checkpoint_every=2)
    checkpoint = tmp_path / "resumable.pt"
    torch.set_num_threads(2)
    half = train_files(dataset_dir, checkpoint, config, preset="small", stop_after=2)
    assert half.iteration == 2
    state = load_checkpoint(checkpoint, keypoint_names=KEYPOINTS67).training
    assert state["iteration"] == 2 and state["config"] == config.to_dict()
    done = train_files(dataset_dir, checkpoint, SMALL, resume=checkpoint)
    assert done.iteration == 4 and done.config == config              # the checkpoint's own schedule
    assert [r["iteration"] for r in done.records] == [3, 4]
    resumed = load_checkpoint(checkpoint, keypoint_names=KEYPOINTS67)
    assert resumed.training["iteration"] == 4 and resumed.meta["iteration"] == 4
    steps = {int(s["step"]) for s in resumed.training["optimizer"]["state"].values()}
    assert steps == {4}                                                 # AdamW kept counting from 2
    log = read_loss_log(f"{checkpoint}.losses.jsonl")
    assert [r["iteration"] for r in log] == [1, 2, 3, 4]


@pytest.mark.slow
def test_batches_mix_wild_images_and_the_paper_schedule_needs_initial_weights(dataset, tmp_path):
    dataset_dir, _ = dataset
    source, _ = read_dataset(dataset_dir)
    record = source.records[0]
    labels = record.annotations[0].keypoints
    body = np.zeros((17, 3))
    for k, name in enumerate(KEYPOINTS67[40:57]):            # the 17 COCO body keypoints, from the lab labels
        body[k] = labels[KEYPOINTS67.index(name)]
    x1, y1, x2, y2 = record.annotations[0].box_px
    wild = {"images": [{"id": 7, "file_name": record.file_name, "width": 128, "height": 160}],
            "annotations": [{"id": 1, "image_id": 7, "iscrowd": 0, "bbox": [x1, y1, x2 - x1, y2 - y1],
                             "keypoints": body.reshape(-1).tolist(), "foot_kpts": [0] * 18,
                             "lefthand_kpts": [0] * 63, "righthand_kpts": [0] * 63}]}
    annotations = tmp_path / "wholebody.json"
    annotations.write_text(json.dumps(wild))
    checkpoint = tmp_path / "mixed.pt"
    result = _run("train", dataset_dir, "-o", checkpoint, "--preset", "small", "--iterations", "2", "--lab-share",
                  "0.5", "--wild", annotations, "--wild-images", dataset_dir / "images", "--threads", "2")
    assert result.exit_code == 0, result.output
    assert load_checkpoint(checkpoint, keypoint_names=KEYPOINTS67).meta["wild_images"] == 1
    result = _run("train", dataset_dir, "-o", tmp_path / "paper.pt", "--preset", "paper")
    assert result.exit_code == 2 and "error [invalid-config]" in result.output and "--init" in result.output
    assert not (tmp_path / "paper.pt").exists()
    result = _run("train", dataset_dir, "-o", tmp_path / "nowild.pt", "--lab-share", "0.8")
    assert result.exit_code == 2 and "error [invalid-dataset]" in result.output and "wild" in result.output
