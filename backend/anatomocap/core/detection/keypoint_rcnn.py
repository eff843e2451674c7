"""The anatomical keypoint model: torchvision's Keypoint R-CNN (ResNet-50 FPN) with 67 keypoints.

ALGORITHMS.md §7 and the paper §III-C: Mask R-CNN's keypoint variant with an FPN backbone, one box per person
and a heatmap per keypoint inside the box; the 67 keypoints are the 40 RRIS40 landmarks then the 27 wild ones
(:data:`anatomocap.core.markerset.KEYPOINTS67`). Input images are scaled so that the short side is 800 px and
the long side at most 1280 px (torchvision's ``min_size``/``max_size``): a 1920×1200 frame becomes 1280×800.

Confidence: the paper uses "the confidence score at the peak" of each keypoint's heatmap as the triangulation
weight. torchvision trains the keypoint head with a cross-entropy over the heatmap's cells, so the spatial
softmax of the head's logits is the model's probability of the keypoint being in each cell; the value of that
softmax at the peak is the confidence in [0, 1] used here. (torchvision's own ``keypoints_scores`` are the raw
logits at the upsampled peak, unbounded, and are not used.)

No weights are shipped or downloaded: the model is built with random weights and a lab's checkpoint is loaded
into it (:mod:`anatomocap.io.keypoint_checkpoint`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torchvision.models.detection import keypointrcnn_resnet50_fpn
from torchvision.models.detection.keypoint_rcnn import KeypointRCNN

from anatomocap.core.detection.base import PersonKeypoints
from anatomocap.core.markerset import KEYPOINTS67

__all__ = ["MAX_SIZE_PX", "MIN_SIZE_PX", "PersonKeypoints", "build_keypoint_rcnn", "heatmap_peak_confidence",
           "model_keypoint_count", "predict_people"]

#: Input scaling of the paper's model: short side 800 px, long side at most 1280 px.
MIN_SIZE_PX = 800
MAX_SIZE_PX = 1280


def build_keypoint_rcnn(num_keypoints: int = len(KEYPOINTS67), *, box_score_thresh: float = 0.05) -> KeypointRCNN:
    """A Keypoint R-CNN (ResNet-50 FPN, two classes: background and person) with random weights, all layers
    trainable (a training schedule freezes what it needs).

    Args:
        num_keypoints: K, the keypoints per person (67 for the anatomical model).
        box_score_thresh: person boxes scoring below this are dropped at inference.
    """
    return keypointrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=2,
                                     num_keypoints=num_keypoints, min_size=MIN_SIZE_PX, max_size=MAX_SIZE_PX,
                                     box_score_thresh=box_score_thresh)


def model_keypoint_count(model: KeypointRCNN) -> int:
    """K of a built model (the channels of its keypoint predictor)."""
    return int(model.roi_heads.keypoint_predictor.kps_score_lowres.out_channels)


def heatmap_peak_confidence(logits: torch.Tensor) -> torch.Tensor:
    """Spatial-softmax probability at each heatmap's peak.

    Args:
        logits: (P, K, H, W) keypoint head logits.

    Returns:
        (P, K) values in [0, 1].
    """
    flat = logits.flatten(start_dim=2)
    return torch.softmax(flat, dim=2).amax(dim=2)


@torch.inference_mode()
def predict_people(model: KeypointRCNN, images_rgb: Sequence[np.ndarray], device: str | torch.device = "cpu",
                   ) -> list[PersonKeypoints]:
    """Run the model on a batch of images.

    Args:
        model: a Keypoint R-CNN (in eval mode on ``device``).
        images_rgb: B images (H, W, 3) uint8 RGB; sizes may differ.
        device: where the model is.

    Returns:
        B results, one per image, people sorted by box score.
    """
    logits: list[torch.Tensor] = []
    hook = model.roi_heads.keypoint_predictor.register_forward_hook(lambda _m, _i, out: logits.append(out))
    try:
        batch = [torch.from_numpy(np.ascontiguousarray(image)).to(device).permute(2, 0, 1).float().div_(255.0)
                 for image in images_rgb]
        outputs = model(batch)
    finally:
        hook.remove()
    counts = [len(out["boxes"]) for out in outputs]
    if logits and sum(counts):
        confidence = heatmap_peak_confidence(logits[0]).split(counts)
    else:
        confidence = [torch.zeros((n, model_keypoint_count(model)), device=device) for n in counts]
    results = []
    for out, conf in zip(outputs, confidence, strict=True):
        keypoints = out["keypoints"].clone()
        keypoints[..., 2] = conf
        order = torch.argsort(out["scores"], descending=True)
        results.append(PersonKeypoints(boxes_px=out["boxes"][order].cpu().numpy().astype(np.float32),
                                       scores=out["scores"][order].cpu().numpy().astype(np.float32),
                                       keypoints=keypoints[order].cpu().numpy().astype(np.float32)))
    return results
