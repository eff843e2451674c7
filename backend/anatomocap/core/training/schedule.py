"""The schedule: learning rate per iteration, the head-only phase, and the model settings a config implies."""

from __future__ import annotations

import bisect

import torch
from torchvision.models.detection.keypoint_rcnn import KeypointRCNN

from anatomocap.core.training.config import TrainingConfig

#: The parameters trainable in the head-only phase (paper: "only the keypoint head is unfrozen").
HEAD_MODULES = ("roi_heads.keypoint_head.", "roi_heads.keypoint_predictor.")


def learning_rate(config: TrainingConfig, iteration: int) -> float:
    """The rate of iteration ``iteration`` (0-based): linear warm-up, then ×``lr_gamma`` at each step reached.

    >>> from anatomocap.core.training.config import PAPER
    >>> [round(learning_rate(PAPER, i), 8) for i in (5000, 425_099, 425_100, 850_100, 3_050_100)]
    [0.02, 0.02, 0.002, 0.0002, 2e-05]
    """
    rate = config.base_lr * config.lr_gamma ** bisect.bisect_right(config.lr_steps, iteration)
    if iteration < config.warmup_iterations:
        alpha = iteration / config.warmup_iterations
        rate *= config.warmup_factor * (1 - alpha) + alpha
    return rate


def head_only(config: TrainingConfig, iteration: int) -> bool:
    """Whether iteration ``iteration`` trains the keypoint head alone."""
    return iteration < config.head_only_until


def set_trainable(model: KeypointRCNN, only_head: bool) -> int:
    """Freeze everything but the keypoint head (``only_head``) or unfreeze every layer; returns the number of
    trainable parameter tensors."""
    count = 0
    for name, parameter in model.named_parameters():
        parameter.requires_grad_(not only_head or name.startswith(HEAD_MODULES))
        count += parameter.requires_grad
    return count


def configure_model(model: KeypointRCNN, config: TrainingConfig) -> KeypointRCNN:
    """Apply the config's input scaling, proposal counts and box sampling to a built model (in place)."""
    model.transform.min_size = (int(config.min_size_px),)
    model.transform.max_size = int(config.max_size_px)
    model.rpn._pre_nms_top_n["training"] = int(config.rpn_pre_nms_train)
    model.rpn._post_nms_top_n["training"] = int(config.rpn_post_nms_train)
    model.roi_heads.fg_bg_sampler.batch_size_per_image = int(config.box_batch_per_image)
    return model


def make_optimizer(model: KeypointRCNN, config: TrainingConfig) -> torch.optim.Optimizer:
    """The optimizer over every parameter (frozen ones get no gradient and are skipped)."""
    parameters = list(model.parameters())
    if config.optimizer == "adamw":
        return torch.optim.AdamW(parameters, lr=config.base_lr, weight_decay=config.weight_decay)
    return torch.optim.SGD(parameters, lr=config.base_lr, momentum=config.momentum, weight_decay=config.weight_decay)
