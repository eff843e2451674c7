"""Keypoint R-CNN checkpoint files: what the training writes and the detection backend loads.

A checkpoint is a ``torch.save`` file of a plain dictionary (loaded with ``weights_only=True``, so a file
cannot run code when it is opened):

- ``format``: ``"anatomocap.keypoint-rcnn"``, ``version``: 1;
- ``keypoint_names``: the K names, in the model's output order (KEYPOINTS67 for the anatomical model);
- ``model``: the model's ``state_dict``;
- ``meta``: JSON-like provenance (training preset, iterations, dataset, …); ``input_min_size_px`` and
  ``input_max_size_px``, when present, are the input scale the model was trained at, and the loaded model
  runs at that scale (otherwise the paper's 800 / 1280 px);
- ``training`` (optional): what resuming a training run needs (optimizer and scheduler state, iteration).

The file's SHA-256 is its identity: the service registers a detector model with it and refuses a file whose
checksum no longer matches.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from torchvision.models.detection.keypoint_rcnn import KeypointRCNN

from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn, model_keypoint_count
from anatomocap.core.errors import InvalidCheckpoint
from anatomocap.io._archive import DEFAULT_MAX_CHECKPOINT_BYTES
from anatomocap.io.torch_payload import KEYPOINT_RCNN


def save_checkpoint(path: str | os.PathLike, model: KeypointRCNN, keypoint_names: Sequence[str], *,
                    meta: dict[str, Any] | None = None, training: dict[str, Any] | None = None) -> str:
    """Write a checkpoint atomically and return its SHA-256.

    Raises:
        InvalidCheckpoint: ``keypoint_names`` does not match the model's keypoint count.
    """
    names = [str(n) for n in keypoint_names]
    if len(names) != model_keypoint_count(model):
        raise InvalidCheckpoint(f"the model predicts {model_keypoint_count(model)} keypoints but "
                                f"{len(names)} names were given", keypoints=len(names))
    members: dict[str, Any] = {"keypoint_names": names, "model": model.state_dict(), "meta": dict(meta or {})}
    if training is not None:
        members["training"] = training
    return KEYPOINT_RCNN.save(path, members)


@dataclass(frozen=True, eq=False)
class LoadedCheckpoint:
    """A checkpoint read back: the model (eval mode, on the CPU) and what came with it."""

    model: KeypointRCNN
    keypoint_names: tuple[str, ...]
    sha256: str
    meta: dict[str, Any] = field(default_factory=dict)
    training: dict[str, Any] | None = None


def read_checkpoint_payload(path: str | os.PathLike, *, sha256: str | None = None,
                            max_unpacked_bytes: int = DEFAULT_MAX_CHECKPOINT_BYTES,
                            display_name: str | None = None) -> tuple[dict[str, Any], str]:
    """The checkpoint's dictionary and the file's SHA-256, after checking format and checksum.

    Only torch's zip format (``torch.save``'s default since torch 1.6) is read, and only when its members
    unpack to at most ``max_unpacked_bytes`` (:func:`anatomocap.io._archive.check_zip`), before
    ``torch.load`` sees it. Errors name the file (or ``display_name``), never its folder (``source``).

    Raises:
        InvalidCheckpoint: missing or unreadable file, not a zip, over the budget, another format, or a
            checksum other than ``sha256``.
    """
    return KEYPOINT_RCNN.read(path, sha256=sha256, max_unpacked_bytes=max_unpacked_bytes,
                              display_name=display_name)


def load_checkpoint(path: str | os.PathLike, *, keypoint_names: Sequence[str] | None = None,
                    sha256: str | None = None,
                    max_unpacked_bytes: int = DEFAULT_MAX_CHECKPOINT_BYTES,
                    display_name: str | None = None) -> LoadedCheckpoint:
    """Build the model the checkpoint describes and load its weights.

    Args:
        path: the checkpoint file.
        keypoint_names: the keypoint set the caller needs (e.g. KEYPOINTS67); ``None`` accepts the file's.
        sha256: the registered checksum, checked before the file is read.
        max_unpacked_bytes: budget of the file's unpacked bytes (see :func:`read_checkpoint_payload`).
        display_name: what errors call the file (default its name): an upload's name, not its temporary file's.

    Raises:
        InvalidCheckpoint: see :func:`read_checkpoint_payload`; a keypoint set other than ``keypoint_names``
            (count or names); weights that do not fit the architecture.
    """
    payload, actual = read_checkpoint_payload(path, sha256=sha256, max_unpacked_bytes=max_unpacked_bytes,
                                              display_name=display_name)
    name = display_name or Path(path).name
    names = tuple(str(n) for n in payload.get("keypoint_names", ()))
    if keypoint_names is not None and tuple(keypoint_names) != names:
        expected = tuple(keypoint_names)
        detail = (f"{name}: the checkpoint has {len(names)} keypoints but {len(expected)} are needed"
                  if len(names) != len(expected) else
                  f"{name}: the checkpoint's keypoints differ from the ones needed: "
                  f"{sorted(set(names) ^ set(expected))[:6] or 'same names in another order'}")
        raise InvalidCheckpoint(detail, source=name, keypoints=len(names), expected_keypoints=len(expected))
    model = build_keypoint_rcnn(len(names))
    try:
        model.load_state_dict(payload["model"])
    except (KeyError, RuntimeError) as exc:
        raise InvalidCheckpoint(f"{name}: weights do not fit a {len(names)}-keypoint Keypoint R-CNN ({exc})"[:600],
                                source=name) from exc
    meta = dict(payload.get("meta", {}))
    if "input_min_size_px" in meta and "input_max_size_px" in meta:
        # A model runs at the input scale it was trained at (the small test preset trains on small images).
        model.transform.min_size = (int(meta["input_min_size_px"]),)
        model.transform.max_size = int(meta["input_max_size_px"])
    model.eval()
    return LoadedCheckpoint(model=model, keypoint_names=names, sha256=actual, meta=meta,
                            training=payload.get("training"))
