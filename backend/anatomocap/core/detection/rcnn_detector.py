"""The anatomical model as a detector backend: a loaded Keypoint R-CNN run on batches of frames (on a GPU when
one is given), the target subject chosen by :class:`~anatomocap.core.detection.base.TargetTracker`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torchvision.models.detection.keypoint_rcnn import KeypointRCNN

from anatomocap.core.detection.base import PersonKeypoints
from anatomocap.core.detection.keypoint_rcnn import model_keypoint_count, predict_people
from anatomocap.core.errors import InvalidCheckpoint


class KeypointRcnnDetector:
    """Keypoint R-CNN inference for one camera's frames.

    Args:
        model: the loaded model (see :func:`anatomocap.io.keypoint_checkpoint.load_checkpoint`).
        keypoint_names: (K,) its keypoint names, in output order.
        name: provenance, e.g. ``"keypoint-rcnn:<sha256>"``.
        device: ``"cpu"``, ``"cuda"``, ``"cuda:1"``.
        batch_size: frames per forward pass (1 on a CPU; 4–8 on a GPU).

    Raises:
        InvalidCheckpoint: ``keypoint_names`` does not match the model's output count.
    """

    def __init__(self, model: KeypointRCNN, keypoint_names: Sequence[str], *, name: str, device: str = "cpu",
                 batch_size: int = 1) -> None:
        names = tuple(keypoint_names)
        if len(names) != model_keypoint_count(model):
            raise InvalidCheckpoint(f"the model predicts {model_keypoint_count(model)} keypoints, {len(names)} "
                                    f"names given", keypoints=model_keypoint_count(model))
        self.name = name
        self.keypoint_names = names
        self.batch_size = int(batch_size)
        self.device = torch.device(device)
        self._model = model.to(self.device).eval()

    def detect(self, frames_rgb: Sequence[np.ndarray]) -> list[PersonKeypoints]:
        """People in each frame, best box first."""
        return predict_people(self._model, frames_rgb, device=self.device)

    def close(self) -> None:
        self._model = self._model.to("cpu")
        if self.device.type == "cuda":
            torch.cuda.empty_cache()
