"""Lab augmenter checkpoint files: what ``anatomocap augmenter train`` writes and ``anatomocap augment --model``
and the service's augment stage load.

A ``torch.save`` file of a plain dictionary, loaded with ``weights_only=True``:

- ``format``: ``"anatomocap.lab-augmenter"``, ``version``: 2 (version 1 held a network learnt from scratch,
  no longer read: retrain it);
- ``kind``: ``"residual"``; ``base``: ``{"name", "sha256"}`` of the augmenter the correction sits on
  (OpenCap's LSTM v0.3, ``io.augmenter_model.MODEL_SHA256``);
- ``keypoint_names``: the K keypoints it was trained from; ``marker_names``: the M corrected markers (RRIS40
  labels); ``offsets_m``: (M, 3) float64 tensor, each marker's correction in its segment's frame, metres;
- ``config``: the training parameters (``AugmenterTrainingConfig.to_dict``); a parameter added after a
  checkpoint was written reads as the value that checkpoint was trained with (:data:`BEFORE_ADDED`), never
  as today's default: ``augmentation.smoothed`` as False (the noisy copies went in unsmoothed) and
  ``segment_frames`` as ``"trunk-x"`` (the offsets are in those frames and are only applied in them);
- ``meta``: JSON-like provenance: ``name``, the training and held-out recordings, the errors with the base's
  beside them, the lab's markers not given, the loss log, ``corrected`` (the markers whose offset is not zero:
  those the training's gate kept) and the gate's record (``training.gate``).

The file's SHA-256 is its identity (checked against the registered one before the file is read). Loading
refuses a residual on another base than the installed one, and one whose markers the base does not give.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from anatomocap.core.augmentation.base import Augmenter
from anatomocap.core.augmenter_training.config import AugmenterTrainingConfig
from anatomocap.core.augmenter_training.residual import ResidualAugmenter, ResidualCorrection
from anatomocap.core.augmenter_training.train import TrainedResidual
from anatomocap.core.errors import InvalidAugmenterModel, InvalidCheckpoint, InvalidConfig
from anatomocap.core.markerset import RRIS40_LABELS, WILD27
from anatomocap.io._archive import DEFAULT_MAX_CHECKPOINT_BYTES
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.io.torch_payload import LAB_AUGMENTER

KIND = "residual"

#: Training parameters added after checkpoints were first written → the value every checkpoint written before
#: then was trained with (a nested parameter as ``{member: {name: value}}``).
BEFORE_ADDED: dict[str, Any] = {"segment_frames": "trunk-x", "augmentation": {"smoothed": False}}


def _as_trained(stored: dict[str, Any]) -> dict[str, Any]:
    """The stored config with the parameters it predates filled in as it was trained (:data:`BEFORE_ADDED`)."""
    filled = dict(stored)
    for name, value in BEFORE_ADDED.items():
        if isinstance(value, dict):
            filled[name] = {**value, **dict(filled.get(name, {}))}
        else:
            filled.setdefault(name, value)
    return filled


def save_augmenter(path: str | os.PathLike, trained: TrainedResidual, *, name: str,
                   meta: dict[str, Any] | None = None) -> str:
    """Write a trained residual atomically and return the file's SHA-256."""
    c = trained.correction
    info = {"name": name, "training": trained.training, "train_error_mm": trained.train_error_mm,
            "holdout_error_mm": trained.holdout_error_mm, "base_train_error_mm": trained.base_train_error_mm,
            "base_holdout_error_mm": trained.base_holdout_error_mm, "log": trained.log,
            "corrected": [n for n, offset in zip(c.marker_names, c.offsets_m, strict=True) if offset.any()],
            **dict(meta or {})}
    return LAB_AUGMENTER.save(path, {"kind": KIND, "base": {"name": c.base_name, "sha256": c.base_sha256},
                                     "keypoint_names": list(trained.keypoint_names),
                                     "marker_names": list(c.marker_names),
                                     "offsets_m": torch.from_numpy(c.offsets_m.copy()),
                                     "config": trained.config.to_dict(), "meta": info})


@dataclass(frozen=True, eq=False)
class LoadedAugmenter:
    """A lab augmenter read back and checked against the installed base."""

    correction: ResidualCorrection
    keypoint_names: tuple[str, ...]
    config: AugmenterTrainingConfig
    sha256: str
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.meta.get("name", "lab augmenter"))

    @property
    def marker_names(self) -> tuple[str, ...]:
        return self.correction.marker_names


def load_augmenter(path: str | os.PathLike, *, sha256: str | None = None,
                   max_unpacked_bytes: int = DEFAULT_MAX_CHECKPOINT_BYTES, display_name: str | None = None,
                   base: Augmenter | None = None) -> LoadedAugmenter:
    """Read a checkpoint and check it fits ``base`` (default: the installed OpenCap LSTM v0.3).

    Raises:
        InvalidCheckpoint: see ``torch_payload.CheckpointFormat.read`` (a detector checkpoint or any other file
            given as an augmenter is named as such); members that do not fit; a model of another marker set
            (corrected markers that are not RRIS40 labels, or input keypoints that are not the wild keypoints our
            detectors give: both named); a residual learnt on another base (both named); corrected markers the
            base does not give (named). Errors call the file ``display_name`` (default its name).
    """
    payload, actual = LAB_AUGMENTER.read(path, sha256=sha256, max_unpacked_bytes=max_unpacked_bytes,
                                         display_name=display_name)
    name = display_name or Path(path).name
    base = load_opencap_lstm() if base is None else base
    try:
        if payload["kind"] != KIND:
            raise InvalidCheckpoint(f"{name}: a lab augmenter of kind {payload['kind']!r}, not {KIND!r}",
                                    source=name)
        config = AugmenterTrainingConfig.from_dict(_as_trained(payload["config"]))
        keypoints = tuple(str(n) for n in payload["keypoint_names"])
        markers = tuple(str(n) for n in payload["marker_names"])
    except (KeyError, TypeError, ValueError, AttributeError, InvalidConfig) as exc:
        raise InvalidCheckpoint(f"{name}: the lab augmenter's members do not fit ({exc})"[:600],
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
    try:
        correction = ResidualCorrection(markers, payload["offsets_m"].numpy(), str(payload["base"]["name"]),
                                        str(payload["base"]["sha256"]), config.segment_frames)
    except (KeyError, TypeError, AttributeError, InvalidAugmenterModel) as exc:
        raise InvalidCheckpoint(f"{name}: the lab augmenter's members do not fit ({exc})"[:600],
                                source=name) from exc
    try:
        ResidualAugmenter(base, correction, name, actual)
    except InvalidAugmenterModel as exc:
        raise InvalidCheckpoint(f"{name}: {exc}", source=name, **exc.fields) from exc
    return LoadedAugmenter(correction, keypoints, config, actual, dict(payload.get("meta", {})))


def load_lab_augmenter(path: str | os.PathLike, *, sha256: str | None = None,
                       base: Augmenter | None = None) -> ResidualAugmenter:
    """The checkpoint as an ``Augmenter`` on top of ``base`` (default: the installed OpenCap LSTM v0.3); see
    :func:`load_augmenter`."""
    base = load_opencap_lstm() if base is None else base
    loaded = load_augmenter(path, sha256=sha256, base=base)
    return ResidualAugmenter(base, loaded.correction, loaded.name, loaded.sha256)
