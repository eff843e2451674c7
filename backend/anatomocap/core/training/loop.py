"""The resumable training loop.

Each iteration takes batch ``i`` of :class:`~anatomocap.core.dataset.sampler.MixedSampler` (a pure function of
the seed and ``i``), sets the learning rate of :func:`~.schedule.learning_rate`, freezes or unfreezes layers
for the head-only phase, and steps the optimizer on the sum of torchvision's Keypoint R-CNN losses (RPN
objectness and box regression, box classifier and regression, keypoint cross-entropy).

Resuming: a checkpoint's ``training`` dictionary (:func:`training_state`) holds the iteration, the optimizer's
state and the config; :func:`train` given it continues with the next batch, so a resumed run sees the same
batches as an uninterrupted one. (The RPN's and box sampler's own random draws come from torch's generator,
reseeded from (seed, iteration) at the start; they are not replayed bit for bit.)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torchvision.models.detection.keypoint_rcnn import KeypointRCNN

from anatomocap.core.dataset.coco import ImageRecord
from anatomocap.core.dataset.sampler import LAB, MixedSampler
from anatomocap.core.errors import InvalidConfig, InvalidDataset
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.core.training.config import TrainingConfig
from anatomocap.core.training.schedule import (
    configure_model,
    head_only,
    learning_rate,
    make_optimizer,
    set_trainable,
)

#: Reads an image of a record: (H, W, 3) uint8 RGB.
ImageLoader = Callable[[ImageRecord], np.ndarray]


@dataclass(frozen=True, eq=False)
class ImageSource:
    """The images of one source (lab or wild) and how to read them."""

    records: Sequence[ImageRecord]
    load: ImageLoader

    def labelled_keypoints(self) -> int:
        return sum(a.labelled for r in self.records for a in r.annotations)


@dataclass
class TrainingOutcome:
    """What a run did: the last completed ``iteration`` (count), and its loss ``records``."""

    iteration: int
    records: list[dict[str, float]] = field(default_factory=list)


def training_state(iteration: int, optimizer: torch.optim.Optimizer, config: TrainingConfig) -> dict[str, Any]:
    """The ``training`` dictionary of a checkpoint: enough to resume after ``iteration`` iterations."""
    return {"iteration": int(iteration), "optimizer": optimizer.state_dict(), "config": config.to_dict()}


def target(record: ImageRecord) -> dict[str, torch.Tensor]:
    """torchvision's training target of one image: boxes (P, 4), labels (P,) all 1, keypoints (P, 67, 3)."""
    boxes = np.stack([a.box_px for a in record.annotations]).astype(np.float32)
    keypoints = np.stack([a.keypoints for a in record.annotations]).astype(np.float32)
    return {"boxes": torch.from_numpy(boxes), "labels": torch.ones(len(boxes), dtype=torch.int64),
            "keypoints": torch.from_numpy(keypoints)}


def check_sources(lab: ImageSource, wild: ImageSource | None) -> None:
    """Raise ``InvalidDataset`` for a source with an image without a person or a keypoint set other than 67,
    and when no image at all has a labelled keypoint."""
    for name, source in (("lab", lab), ("wild", wild)):
        if source is None:
            continue
        for record in source.records:
            if not record.annotations:
                raise InvalidDataset(f"{name} image {record.file_name} has no annotated person", image=record.file_name)
            if any(a.keypoints.shape != (len(KEYPOINTS67), 3) for a in record.annotations):
                raise InvalidDataset(f"{name} image {record.file_name}: keypoints are not 67 × 3",
                                     image=record.file_name)
    total = lab.labelled_keypoints() + (wild.labelled_keypoints() if wild is not None else 0)
    if total == 0:
        raise InvalidDataset(f"the dataset ({len(lab.records)} lab images"
                             f"{f', {len(wild.records)} wild' if wild is not None else ''}) has no labelled keypoint",
                             images=len(lab.records))


def _to_tensor(image_rgb: np.ndarray, device: torch.device) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(image_rgb)).to(device).permute(2, 0, 1).float().div_(255.0)


def train(model: KeypointRCNN, lab: ImageSource, wild: ImageSource | None, config: TrainingConfig, *,
          device: str | torch.device = "cpu", resume: dict[str, Any] | None = None,
          on_record: Callable[[dict[str, float]], None] | None = None,
          on_checkpoint: Callable[[int, dict[str, Any]], None] | None = None,
          stop_after: int | None = None) -> TrainingOutcome:
    """Train ``model`` in place.

    Args:
        model: a Keypoint R-CNN with 67 keypoints (random or initial weights, or resumed ones).
        lab, wild: the two sources (``wild`` may be None with a lab share of 1).
        config: the schedule.
        device: where to train (``"cpu"``, ``"cuda"``).
        resume: a checkpoint's ``training`` dictionary; the run continues after its iteration.
        on_record: called with each loss record (``iteration``, ``lr``, ``head_only``, ``loss``, each loss,
            ``seconds``) every ``log_every`` iterations.
        on_checkpoint: called with (iterations done, :func:`training_state`) every ``checkpoint_every``
            iterations and after the last one; the caller writes the checkpoint.
        stop_after: end after this many iterations in total even if the schedule goes on (a later call with
            ``resume`` continues).

    Returns:
        The iterations done and the records of this call.

    Raises:
        InvalidDataset: see :func:`check_sources`; a lab share that needs a missing source.
        InvalidConfig: a resume state from another config, or a loss that is not finite.
    """
    check_sources(lab, wild)
    device = torch.device(device)
    start = 0
    if resume is not None:
        if resume.get("config") != config.to_dict():
            raise InvalidConfig("the checkpoint was trained with another training config; resume with the same "
                                "preset and overrides", field="config")
        start = int(resume["iteration"])
    torch.manual_seed(config.seed * 1_000_003 + start)
    sampler = MixedSampler(len(lab.records), len(wild.records) if wild is not None else 0, config.batch_size,
                           config.lab_share, config.seed)
    configure_model(model, config).to(device).train()
    optimizer = make_optimizer(model, config)
    if resume is not None:
        optimizer.load_state_dict(resume["optimizer"])
    end = config.iterations if stop_after is None else min(config.iterations, int(stop_after))
    outcome = TrainingOutcome(iteration=start)
    phase: bool | None = None
    began = time.monotonic()
    for iteration in range(start, end):
        if head_only(config, iteration) != phase:
            phase = head_only(config, iteration)
            set_trainable(model, phase)
        rate = learning_rate(config, iteration)
        for group in optimizer.param_groups:
            group["lr"] = rate
        images, targets = [], []
        for source, index in sampler.batch(iteration):
            record = (lab if source == LAB else wild).records[index]
            images.append(_to_tensor((lab if source == LAB else wild).load(record), device))
            targets.append({k: v.to(device) for k, v in target(record).items()})
        losses = model(images, targets)
        loss = sum(losses.values())
        if not math.isfinite(float(loss.detach())):
            raise InvalidConfig(f"the loss became {float(loss.detach())} at iteration {iteration}: lower the learning "
                                f"rate", field="base_lr", iteration=iteration)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if config.grad_clip_norm > 0:
            torch.nn.utils.clip_grad_norm_([p for p in model.parameters() if p.requires_grad], config.grad_clip_norm)
        optimizer.step()
        done = iteration + 1
        outcome.iteration = done
        if done % config.log_every == 0 or done == end:
            record = {"iteration": done, "lr": rate, "head_only": bool(phase), "loss": float(loss.detach()),
                      **{name: float(value.detach()) for name, value in losses.items()},
                      "seconds": round(time.monotonic() - began, 3)}
            outcome.records.append(record)
            if on_record is not None:
                on_record(record)
        if on_checkpoint is not None and (done % config.checkpoint_every == 0 or done == end):
            on_checkpoint(done, training_state(done, optimizer, config))
    model.eval()
    return outcome
