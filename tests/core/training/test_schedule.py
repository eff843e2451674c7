"""The paper's schedule as a preset (learning-rate steps, head-only phase), config validation, model settings,
and a dataset without labelled keypoints refused before any training."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from anatomocap.core.dataset.coco import Annotation, ImageRecord
from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn
from anatomocap.core.errors import InvalidConfig, InvalidDataset
from anatomocap.core.training.config import PAPER, SMALL, TrainingConfig, preset
from anatomocap.core.training.loop import ImageSource, train
from anatomocap.core.training.schedule import configure_model, head_only, learning_rate, set_trainable


def test_paper_preset_is_the_papers_schedule():
    assert (PAPER.base_lr, PAPER.batch_size, PAPER.iterations) == (0.02, 8, 3_100_000)
    assert PAPER.lr_steps == (425_100, 850_100, 3_050_100) and PAPER.lr_gamma == 0.1
    assert PAPER.head_only_until == 1_250_000 and PAPER.lab_share == 0.8
    assert (PAPER.min_size_px, PAPER.max_size_px) == (800, 1280) and PAPER.needs_initial_weights
    expected = {1000: 0.02, 425_099: 0.02, 425_100: 0.002, 850_099: 0.002, 850_100: 0.0002,
                3_050_099: 0.0002, 3_050_100: 0.00002, 3_099_999: 0.00002}
    for iteration, rate in expected.items():
        assert learning_rate(PAPER, iteration) == pytest.approx(rate, rel=1e-12), iteration
    assert learning_rate(PAPER, 0) == pytest.approx(0.02 * 0.001)           # Detectron2's warm-up start
    assert learning_rate(PAPER, 500) == pytest.approx(0.02 * (0.001 * 0.5 + 0.5))
    assert head_only(PAPER, 1_249_999) and not head_only(PAPER, 1_250_000)
    assert not head_only(SMALL, 0) and preset("small") is SMALL


def test_config_round_trip_and_validation():
    assert TrainingConfig.from_dict(PAPER.to_dict()) == PAPER
    assert SMALL.with_overrides(iterations=5, base_lr=None).iterations == 5
    with pytest.raises(InvalidConfig, match="unknown training parameters"):
        TrainingConfig.from_dict({**SMALL.to_dict(), "epochs": 3})
    with pytest.raises(InvalidConfig, match="lr_steps"):
        SMALL.with_overrides(lr_steps=(50, 10))
    with pytest.raises(InvalidConfig, match="optimizer"):
        SMALL.with_overrides(optimizer="lion")
    with pytest.raises(InvalidConfig, match="preset"):
        preset("huge")


def test_head_only_phase_freezes_all_but_the_keypoint_head_and_the_model_takes_the_sizes():
    model = build_keypoint_rcnn()
    head = set_trainable(model, True)
    trainable = {name for name, p in model.named_parameters() if p.requires_grad}
    assert head == len(trainable) > 0
    assert all(name.startswith(("roi_heads.keypoint_head.", "roi_heads.keypoint_predictor.")) for name in trainable)
    assert set_trainable(model, False) == len(list(model.parameters()))
    configure_model(model, SMALL)
    assert model.transform.min_size == (128,) and model.transform.max_size == 160
    assert model.roi_heads.fg_bg_sampler.batch_size_per_image == SMALL.box_batch_per_image


def test_no_labelled_keypoint_is_refused_before_training():
    record = ImageRecord("a.png", (64, 64), "lab", (Annotation(np.zeros((67, 3)), np.array([1.0, 1, 30, 60])),))
    loads = []
    source = ImageSource([record], lambda r: loads.append(r) or np.zeros((64, 64, 3), np.uint8))
    model = build_keypoint_rcnn()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    with pytest.raises(InvalidDataset, match="no labelled keypoint"):
        train(model, source, None, SMALL)
    assert loads == [] and all(torch.equal(before[k], v) for k, v in model.state_dict().items())
    with pytest.raises(InvalidDataset, match="wild images"):
        record2 = ImageRecord("b.png", (64, 64), "lab",
                              (Annotation(np.full((67, 3), 2.0), np.array([1.0, 1, 30, 60])),))
        train(model, ImageSource([record2], source.load), None, SMALL.with_overrides(lab_share=0.8))
