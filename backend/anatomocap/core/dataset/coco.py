"""COCO keypoint documents with the 67 keypoints, and COCO-WholeBody mapped to the 27 wild keypoints.

Export (paper §III-C, ALGORITHMS.md §7): one ``person`` category whose ``keypoints`` are :data:`KEYPOINTS67`;
each annotation's ``keypoints`` is 67 × (x, y, v) with COCO's visibility (2 visible, 1 labelled but hidden,
0 unlabelled with x = y = 0), ``num_keypoints`` the labelled count, ``bbox`` [x, y, w, h] the silhouette box.
Pixel coordinates keep the project's OpenCV convention (the origin at the centre of the top-left pixel); the
document says so in ``info``. Images carry ``source`` (``lab`` or ``wild``), ``camera`` and ``frame``.

COCO-WholeBody (Jin et al., ECCV 2020) annotations hold ``keypoints`` (the 17 COCO body keypoints),
``foot_kpts`` (6: left big toe, left small toe, left heel, then the right ones), ``lefthand_kpts`` and
``righthand_kpts`` (21 each: wrist, then thumb 1–4, forefinger 1–4, middle 1–4, ring 1–4, pinky 1–4). The 27
wild keypoints are body 0–16, foot 0–5, and per hand index 5 (``forefinger1``) and 17 (``pinky_finger1``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from anatomocap.core.errors import InvalidDataset
from anatomocap.core.markerset import KEYPOINTS67, WILD27

PIXEL_CONVENTION = "opencv: (0, 0) is the centre of the top-left pixel"

#: (field of a COCO-WholeBody annotation, index in it) of each wild keypoint, in WILD27 order.
WHOLEBODY_SOURCES: tuple[tuple[str, int], ...] = (
    *(("keypoints", i) for i in range(17)),
    *(("foot_kpts", i) for i in range(6)),
    ("lefthand_kpts", 5), ("lefthand_kpts", 17), ("righthand_kpts", 5), ("righthand_kpts", 17),
)
_WHOLEBODY_LENGTHS = {"keypoints": 17, "foot_kpts": 6, "lefthand_kpts": 21, "righthand_kpts": 21}


@dataclass(frozen=True, eq=False)
class Annotation:
    """One person in one image.

    Attributes:
        keypoints: (67, 3) x_px, y_px, visibility (0, 1, 2); x = y = 0 where the visibility is 0.
        box_px: (4,) x1, y1, x2, y2.
    """

    keypoints: np.ndarray
    box_px: np.ndarray

    @property
    def labelled(self) -> int:
        return int(np.sum(self.keypoints[:, 2] > 0))


@dataclass(frozen=True, eq=False)
class ImageRecord:
    """An image of the dataset and its people.

    Attributes:
        file_name: path relative to the dataset's image folder.
        size_px: (width, height).
        source: ``"lab"`` or ``"wild"``.
        annotations: the people (one for a lab image: the subject).
        camera, frame, trial: where a lab image comes from ("" / -1 for wild images).
    """

    file_name: str
    size_px: tuple[int, int]
    source: str
    annotations: tuple[Annotation, ...]
    camera: str = ""
    frame: int = -1
    trial: str = ""


def annotation_keypoints(keypoints_px: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """(K, 3) COCO triplets from (K, 2) pixels and (K,) visibility; unlabelled rows become (0, 0, 0)."""
    out = np.zeros((len(flags), 3))
    labelled = np.asarray(flags) > 0
    out[labelled, :2] = np.asarray(keypoints_px)[labelled]
    out[:, 2] = np.where(labelled, flags, 0)
    return out


def to_coco(records: Sequence[ImageRecord], *, info: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A COCO keypoint document (see the module docstring).

    Raises:
        InvalidDataset: no image, or not a single labelled keypoint in the whole dataset (nothing to train).
    """
    if not records:
        raise InvalidDataset("the dataset has no image", images=0)
    total = sum(a.labelled for r in records for a in r.annotations)
    if total == 0:
        raise InvalidDataset(f"none of the {len(records)} images has a labelled keypoint", images=len(records))
    images, annotations = [], []
    for image_id, record in enumerate(records, start=1):
        images.append({"id": image_id, "file_name": record.file_name, "width": int(record.size_px[0]),
                       "height": int(record.size_px[1]), "source": record.source, "camera": record.camera,
                       "frame": int(record.frame), "trial": record.trial})
        for annotation in record.annotations:
            x1, y1, x2, y2 = (float(v) for v in annotation.box_px)
            annotations.append({"id": len(annotations) + 1, "image_id": image_id, "category_id": 1,
                                "iscrowd": 0, "bbox": [x1, y1, x2 - x1, y2 - y1], "area": (x2 - x1) * (y2 - y1),
                                "num_keypoints": annotation.labelled,
                                "keypoints": [round(float(v), 3) if i % 3 < 2 else int(v)
                                              for i, v in enumerate(annotation.keypoints.reshape(-1))]})
    return {"info": {"description": "anatomocap 67-keypoint training set", "pixel_convention": PIXEL_CONVENTION,
                     **dict(info or {})},
            "images": images, "annotations": annotations,
            "categories": [{"id": 1, "name": "person", "supercategory": "person", "keypoints": list(KEYPOINTS67),
                            "skeleton": []}]}


def _triplets(document_name: str, annotation: Mapping[str, Any], name: str) -> np.ndarray:
    values = annotation.get(name)
    expected = _WHOLEBODY_LENGTHS[name]
    if values is None:
        if name == "keypoints":
            raise InvalidDataset(f"{document_name}: annotation {annotation.get('id')} has no 'keypoints'",
                                 annotation=annotation.get("id"))
        return np.zeros((expected, 3))
    array = np.asarray(values, dtype=np.float64)
    if array.size != 3 * expected:
        raise InvalidDataset(f"{document_name}: annotation {annotation.get('id')} has {array.size} values in "
                             f"{name!r}, COCO-WholeBody has {3 * expected}", annotation=annotation.get("id"),
                             field=name)
    return array.reshape(expected, 3)


def wholebody_wild27(annotation: Mapping[str, Any], document_name: str = "COCO-WholeBody") -> np.ndarray:
    """(67, 3) keypoints of one COCO-WholeBody person: the 27 wild ones filled, the 40 anatomical unlabelled.

    A wild keypoint is labelled (visibility kept, at least 1) when its source visibility is > 0.
    """
    fields = {name: _triplets(document_name, annotation, name) for name in _WHOLEBODY_LENGTHS}
    out = np.zeros((len(KEYPOINTS67), 3))
    offset = KEYPOINTS67.index(WILD27[0])
    for k, (name, index) in enumerate(WHOLEBODY_SOURCES):
        x, y, v = fields[name][index]
        if v > 0:
            out[offset + k] = (x, y, min(int(v), 2))
    return out


def wholebody_records(document: Mapping[str, Any], document_name: str = "COCO-WholeBody",
                      *, min_keypoints: int = 1) -> list[ImageRecord]:
    """The wild images of a COCO-WholeBody document (or a subset of one), mapped to the 67 keypoints.

    Crowd annotations and people with fewer than ``min_keypoints`` labelled wild keypoints are skipped, and
    images left without a person are dropped. Boxes come from the annotation's ``bbox`` [x, y, w, h].

    Raises:
        InvalidDataset: not a COCO document (no ``images``/``annotations`` lists), a malformed annotation, or no
            usable person at all.
    """
    images = document.get("images") if isinstance(document, Mapping) else None
    annotations = document.get("annotations") if isinstance(document, Mapping) else None
    if not isinstance(images, list) or not isinstance(annotations, list):
        raise InvalidDataset(f"{document_name}: not a COCO document (needs 'images' and 'annotations' lists)",
                             source=document_name)
    people: dict[Any, list[Annotation]] = {}
    for annotation in annotations:
        if annotation.get("iscrowd", 0):
            continue
        keypoints = wholebody_wild27(annotation, document_name)
        if int(np.sum(keypoints[:, 2] > 0)) < min_keypoints:
            continue
        bbox = annotation.get("bbox")
        if not isinstance(bbox, list) or len(bbox) != 4 or bbox[2] <= 0 or bbox[3] <= 0:
            raise InvalidDataset(f"{document_name}: annotation {annotation.get('id')} has no valid bbox",
                                 annotation=annotation.get("id"))
        x, y, w, h = (float(v) for v in bbox)
        people.setdefault(annotation.get("image_id"), []).append(
            Annotation(keypoints=keypoints, box_px=np.array([x, y, x + w, y + h])))
    records = [ImageRecord(file_name=str(image["file_name"]), size_px=(int(image["width"]), int(image["height"])),
                           source="wild", annotations=tuple(people[image["id"]]))
               for image in images if image.get("id") in people]
    if not records:
        raise InvalidDataset(f"{document_name}: no person with a labelled wild keypoint", source=document_name)
    return records


def from_coco(document: Mapping[str, Any], document_name: str = "dataset") -> list[ImageRecord]:
    """Read back a document written by :func:`to_coco`.

    Raises:
        InvalidDataset: another keypoint set than :data:`KEYPOINTS67`, or not a COCO document.
    """
    try:
        names = document["categories"][0]["keypoints"]
        images, annotations = document["images"], document["annotations"]
    except (KeyError, IndexError, TypeError) as exc:
        raise InvalidDataset(f"{document_name}: not a COCO keypoint document ({exc!r})", source=document_name) from exc
    if list(names) != list(KEYPOINTS67):
        raise InvalidDataset(f"{document_name}: its {len(names)} keypoints are not the 67 of the anatomical model",
                             source=document_name, keypoints=len(names))
    people: dict[int, list[Annotation]] = {}
    for annotation in annotations:
        keypoints = np.asarray(annotation["keypoints"], dtype=np.float64).reshape(len(KEYPOINTS67), 3)
        x, y, w, h = annotation["bbox"]
        people.setdefault(annotation["image_id"], []).append(Annotation(keypoints, np.array([x, y, x + w, y + h])))
    return [ImageRecord(file_name=image["file_name"], size_px=(image["width"], image["height"]),
                        source=image.get("source", "lab"), annotations=tuple(people.get(image["id"], ())),
                        camera=image.get("camera", ""), frame=int(image.get("frame", -1)),
                        trial=image.get("trial", ""))
            for image in images]
