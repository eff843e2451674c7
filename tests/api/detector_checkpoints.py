"""Checkpoint files for the detector-model registry tests, made once per session."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.io.keypoint_checkpoint import save_checkpoint


@pytest.fixture(scope="session")
def checkpoint67(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 67-keypoint checkpoint with random weights (seeded)."""
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("checkpoints") / "random67.pt"
    save_checkpoint(path, build_keypoint_rcnn(len(KEYPOINTS67)), KEYPOINTS67, meta={"preset": "none"})
    return path


@pytest.fixture(scope="session")
def checkpoint17(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A checkpoint of another keypoint set (COCO's 17)."""
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("checkpoints") / "coco17.pt"
    save_checkpoint(path, build_keypoint_rcnn(17), [f"k{i}" for i in range(17)])
    return path
