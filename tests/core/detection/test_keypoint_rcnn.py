"""The anatomical model's backend: a 67-keypoint Keypoint R-CNN builds, round-trips through its checkpoint
file, and runs on the CPU on a real frame at 1280×800 with the contract's shapes."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn, heatmap_peak_confidence, predict_people
from anatomocap.core.detection.rcnn_detector import KeypointRcnnDetector
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.io.keypoint_checkpoint import load_checkpoint, save_checkpoint
from tests.core.detection.conftest import real_frames


def test_confidence_is_the_softmax_peak_of_each_heatmap():
    logits = torch.randn(2, 3, 8, 8, generator=torch.Generator().manual_seed(0))
    flat = logits.numpy().reshape(2, 3, -1)
    expected = (np.exp(flat) / np.exp(flat).sum(axis=2, keepdims=True)).max(axis=2)
    np.testing.assert_allclose(heatmap_peak_confidence(logits).numpy(), expected, rtol=1e-6)


def test_checkpoint_round_trip_keeps_the_weights(tmp_path):
    torch.manual_seed(0)
    model = build_keypoint_rcnn()
    sha256 = save_checkpoint(tmp_path / "m.pt", model, KEYPOINTS67, meta={"preset": "test"})
    loaded = load_checkpoint(tmp_path / "m.pt", keypoint_names=KEYPOINTS67, sha256=sha256)
    assert loaded.keypoint_names == KEYPOINTS67 and loaded.meta == {"preset": "test"}
    for name, tensor in model.state_dict().items():
        assert torch.equal(tensor, loaded.model.state_dict()[name]), name


@pytest.mark.realdata
@pytest.mark.slow
def test_runs_on_a_real_frame_at_1280_by_800(demo_videos, tmp_path):
    torch.manual_seed(0)
    torch.set_num_threads(2)
    sha256 = save_checkpoint(tmp_path / "m.pt", build_keypoint_rcnn(), KEYPOINTS67)
    loaded = load_checkpoint(tmp_path / "m.pt", keypoint_names=KEYPOINTS67, sha256=sha256)
    portrait = real_frames(demo_videos[2], 1)[0]  # 1088×1920: the middle 1088×680 band, scaled to 1280×800
    band = portrait[620:1300]
    frame = cv2.cvtColor(cv2.resize(band, (1280, 800), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB)
    sizes = []
    hook = loaded.model.backbone.register_forward_hook(lambda _m, inputs, _o: sizes.append(inputs[0].shape[-2:]))
    detector = KeypointRcnnDetector(loaded.model, loaded.keypoint_names, name=f"keypoint-rcnn:{sha256}")
    (people,) = detector.detect([frame])
    hook.remove()
    assert tuple(sizes[0]) == (800, 1280)  # the model's input scaling keeps 1280×800 as it is
    n = len(people.scores)
    assert people.boxes_px.shape == (n, 4) and people.keypoints.shape == (n, 67, 3)
    if n:
        assert ((people.keypoints[..., 2] >= 0) & (people.keypoints[..., 2] <= 1)).all()
        assert (people.boxes_px[:, [0, 2]] >= 0).all() and (people.boxes_px[:, [0, 2]] <= 1280).all()
        assert np.all(np.diff(people.scores) <= 0)


def test_predict_people_on_an_empty_batch_member():
    model = build_keypoint_rcnn(5, box_score_thresh=1.0).eval()  # nothing passes: no person
    (people,) = predict_people(model, [np.zeros((64, 96, 3), np.uint8)])
    assert people.keypoints.shape == (0, 5, 3) and people.boxes_px.shape == (0, 4)


def test_a_checkpoint_trained_at_another_scale_runs_at_that_scale(tmp_path):
    model = build_keypoint_rcnn(5)
    save_checkpoint(tmp_path / "small.pt", model, [f"k{i}" for i in range(5)],
                    meta={"input_min_size_px": 160, "input_max_size_px": 256})
    loaded = load_checkpoint(tmp_path / "small.pt")
    assert loaded.model.transform.min_size == (160,) and loaded.model.transform.max_size == 256
    save_checkpoint(tmp_path / "paper.pt", model, [f"k{i}" for i in range(5)])
    assert load_checkpoint(tmp_path / "paper.pt").model.transform.min_size == (800,)
