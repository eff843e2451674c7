"""Training datasets on disk: a folder with ``annotations.json`` (COCO keypoints, 67 keypoints) and ``images/``;
COCO-WholeBody annotation files; loss logs.

A dataset folder is written whole or not at all: images and annotations go to a hidden sibling folder that is
renamed into place once complete (an existing dataset is never overwritten or mixed with a new one).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from anatomocap.core.dataset.coco import ImageRecord, from_coco, to_coco, wholebody_records
from anatomocap.core.errors import InvalidDataset
from anatomocap.core.training.loop import ImageSource
from anatomocap.io._files import atomic_path

ANNOTATIONS = "annotations.json"
IMAGES = "images"


class DatasetWriter:
    """Collects images and records into a staging folder (see :func:`dataset_writer`)."""

    def __init__(self, staging: Path) -> None:
        self.staging = staging
        self.records: list[ImageRecord] = []
        (staging / IMAGES).mkdir(parents=True)

    def add(self, record: ImageRecord, image_rgb: np.ndarray) -> None:
        """Write one image (PNG, lossless) under ``images/<record.file_name>`` and keep its record."""
        path = self.staging / IMAGES / record.file_name
        path.parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2BGR)):
            raise OSError(f"cannot write {path}")
        self.records.append(record)


@contextmanager
def dataset_writer(folder: str | os.PathLike, info: dict[str, Any]) -> Iterator[DatasetWriter]:
    """Write a dataset folder atomically.

    Raises:
        InvalidDataset: ``folder`` exists already; no image was added or none has a labelled keypoint (the
            staging folder is removed and nothing appears at ``folder``).
    """
    target = Path(folder)
    if target.exists():
        raise InvalidDataset(f"{target}: already exists; choose a new dataset folder", source=str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        writer = DatasetWriter(staging)
        yield writer
        document = to_coco(writer.records, info=info)
        (staging / ANNOTATIONS).write_text(json.dumps(document))
        os.replace(staging, target)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


def _loader(images_dir: Path):
    def load(record: ImageRecord) -> np.ndarray:
        image = cv2.imread(str(images_dir / record.file_name), cv2.IMREAD_COLOR)
        if image is None:
            raise InvalidDataset(f"{images_dir / record.file_name}: missing or unreadable image",
                                 image=record.file_name)
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)

    return load


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidDataset(f"{path}: not a readable JSON file ({exc})", source=str(path)) from exc


def read_dataset(folder: str | os.PathLike) -> tuple[ImageSource, dict[str, Any]]:
    """A dataset folder as an image source, and its ``info``.

    Raises:
        InvalidDataset: no ``annotations.json``, or one that is not a 67-keypoint COCO document.
    """
    folder = Path(folder)
    path = folder / ANNOTATIONS
    if not path.is_file():
        raise InvalidDataset(f"{folder}: not a dataset folder (no {ANNOTATIONS})", source=str(folder))
    document = _read_json(path)
    records = [r for r in from_coco(document, str(path)) if r.annotations]
    return ImageSource(records, _loader(folder / IMAGES)), dict(document.get("info", {}))


def read_wholebody(annotations: str | os.PathLike, images_dir: str | os.PathLike) -> ImageSource:
    """A COCO-WholeBody annotation file (or a subset of one) mapped to the 27 wild keypoints.

    Raises:
        InvalidDataset: an unreadable file, not COCO-WholeBody, or no usable person.
    """
    path = Path(annotations)
    records = wholebody_records(_read_json(path), str(path))
    return ImageSource(records, _loader(Path(images_dir)))


def append_loss_record(path: str | os.PathLike, record: dict[str, Any]) -> None:
    """Append one JSON line to a loss log (a line is written whole with one ``write``)."""
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(record) + "\n")


def read_loss_log(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a loss log, in order."""
    return [json.loads(line) for line in Path(path).read_text(encoding="utf-8").splitlines() if line.strip()]


def write_json(path: str | os.PathLike, document: dict[str, Any]) -> None:
    """Write a JSON document atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(document, indent=2))
