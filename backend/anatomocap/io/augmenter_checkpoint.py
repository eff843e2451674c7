"""Lab augmenter checkpoint files: what ``anatomocap augmenter train`` writes and ``anatomocap augment --model``
and the service's augment stage load.

A ``torch.save`` file of a plain dictionary, loaded with ``weights_only=True``:

- ``format``: ``"anatomocap.lab-augmenter"``, ``version``: 1;
- ``keypoint_names``: the K input keypoints (COCO-WholeBody names), in order; ``marker_names``: the M output
  markers (RRIS40 labels);
- ``config``: the training parameters (``AugmenterTrainingConfig.to_dict``: network, rate, augmentations);
- ``model``: the network's ``state_dict`` (the input standardisation included);
- ``meta``: JSON-like provenance: ``name``, the training and held-out recordings, the held-out error, the
  best iteration, training time, the loss log.

The file's SHA-256 is its identity (checked against the registered one before the file is read).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anatomocap.core.augmenter_training.config import AugmenterTrainingConfig
from anatomocap.core.augmenter_training.lab import LabAugmenter
from anatomocap.core.augmenter_training.model import SequenceAugmenterNet
from anatomocap.core.augmenter_training.train import TrainedAugmenter
from anatomocap.core.errors import InvalidCheckpoint, InvalidConfig
from anatomocap.core.markerset import RRIS40_LABELS, WILD27
from anatomocap.io._archive import DEFAULT_MAX_CHECKPOINT_BYTES
from anatomocap.io.torch_payload import LAB_AUGMENTER


def save_augmenter(path: str | os.PathLike, trained: TrainedAugmenter, *, name: str,
                   meta: dict[str, Any] | None = None) -> str:
    """Write a trained augmenter atomically and return the file's SHA-256."""
    info = {"name": name, "training": trained.training, "holdout_error_mm": trained.holdout_error_mm,
            "best_iteration": trained.best_iteration, "log": trained.log, **dict(meta or {})}
    return LAB_AUGMENTER.save(path, {"keypoint_names": list(trained.keypoint_names),
                                     "marker_names": list(trained.marker_names), "config": trained.config.to_dict(),
                                     "model": trained.net.state_dict(), "meta": info})


@dataclass(frozen=True, eq=False)
class LoadedAugmenter:
    """A lab augmenter read back: the network (eval mode, CPU) and what it needs and gives."""

    net: SequenceAugmenterNet
    keypoint_names: tuple[str, ...]
    marker_names: tuple[str, ...]
    config: AugmenterTrainingConfig
    sha256: str
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.meta.get("name", "lab augmenter"))


def load_augmenter(path: str | os.PathLike, *, sha256: str | None = None,
                   max_unpacked_bytes: int = DEFAULT_MAX_CHECKPOINT_BYTES,
                   display_name: str | None = None) -> LoadedAugmenter:
    """Build the network a checkpoint describes and load its weights.

    Raises:
        InvalidCheckpoint: see ``torch_payload.CheckpointFormat.read`` (a detector checkpoint or any other file
            given as an augmenter is named as such); parameters or weights that do not fit the network; a model
            of another marker set (output markers that are not RRIS40 labels, or input keypoints that are not the
            wild keypoints our detectors give: both named). Errors call the file ``display_name`` (default its
            name).
    """
    payload, actual = LAB_AUGMENTER.read(path, sha256=sha256, max_unpacked_bytes=max_unpacked_bytes,
                                         display_name=display_name)
    name = display_name or Path(path).name
    try:
        config = AugmenterTrainingConfig.from_dict(payload["config"])
        keypoints = tuple(str(n) for n in payload["keypoint_names"])
        markers = tuple(str(n) for n in payload["marker_names"])
        net = SequenceAugmenterNet(3 * len(keypoints) + 2, len(markers), config.network)
        net.load_state_dict(payload["model"])
    except (KeyError, TypeError, RuntimeError, InvalidConfig) as exc:
        raise InvalidCheckpoint(f"{name}: the lab augmenter's parameters or weights do not fit ({exc})"[:600],
                                source=name) from exc
    foreign = [m for m in markers if m not in RRIS40_LABELS]
    if foreign:
        raise InvalidCheckpoint(f"{name}: the lab augmenter gives markers of another marker set: {foreign[:10]} are "
                                "not RRIS40 labels (MARKERSET.md), and the joint centres and kinematics read RRIS40 "
                                "markers; train it on recordings whose markers are mapped to RRIS40 labels",
                                source=name, foreign_markers=foreign)
    unknown = [k for k in keypoints if k not in WILD27]
    if unknown:
        raise InvalidCheckpoint(f"{name}: the lab augmenter reads keypoints no detector here gives: {unknown[:10]} "
                                "are not among the wild keypoints (COCO-WholeBody names, MARKERSET.md)",
                                source=name, foreign_keypoints=unknown)
    net.eval()
    return LoadedAugmenter(net, keypoints, markers, config, actual, dict(payload.get("meta", {})))


def load_lab_augmenter(path: str | os.PathLike, *, sha256: str | None = None) -> LabAugmenter:
    """The checkpoint as an ``Augmenter`` (``core.augmenter_training.lab.LabAugmenter``); see
    :func:`load_augmenter`."""
    loaded = load_augmenter(path, sha256=sha256)
    return LabAugmenter(loaded.net, loaded.keypoint_names, loaded.marker_names, loaded.config.rate_hz,
                        loaded.name, loaded.sha256)
