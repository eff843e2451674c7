"""OpenPose-style JSON folders (as OpenPose and Pose2Sim write them): one folder per camera, one file per frame
(``<name>.<frame>.json`` or ``<name>_<frame>_keypoints.json``), each with ``people[*].pose_keypoints_2d`` =
x_px, y_px, confidence per keypoint; (0, 0, 0) means not detected.

The layouts of OpenPose's body models are given with their keypoints' COCO-WholeBody names (``UpperNeck``,
``HeadTop``, ``Neck`` and ``MidHip`` have none and keep OpenPose's names). When a frame shows several people,
the target subject is chosen as for every detector (:class:`~anatomocap.core.detection.base.TargetTracker`).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from anatomocap.core.detection.base import PersonKeypoints, TargetTracker, keypoint_box
from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidDetections

_COCO17 = ("nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
           "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee",
           "right_knee", "left_ankle", "right_ankle")
_FEET = ("left_big_toe", "left_small_toe", "left_heel", "right_big_toe", "right_small_toe", "right_heel")

#: OpenPose body layouts: keypoint names in file order.
LAYOUTS: dict[str, tuple[str, ...]] = {
    "BODY_25B": _COCO17 + ("UpperNeck", "HeadTop") + _FEET,
    "BODY_25": ("nose", "Neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
                "left_wrist", "MidHip", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee",
                "left_ankle", "right_eye", "left_eye", "right_ear", "left_ear") + _FEET,
    "COCO": ("nose", "Neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder", "left_elbow",
             "left_wrist", "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
             "right_eye", "left_eye", "right_ear", "left_ear"),
    "HALPE_26": _COCO17 + ("head", "Neck", "hip") + _FEET,
}

_FRAME_NUMBER = re.compile(r"(\d+)(?:_keypoints)?\.json$")


def _frame_files(folder: Path) -> list[Path]:
    files = [p for p in folder.iterdir() if p.suffix == ".json" and _FRAME_NUMBER.search(p.name)]
    return sorted(files, key=lambda p: int(_FRAME_NUMBER.search(p.name).group(1)))


def _people(path: Path, n_keypoints: int) -> PersonKeypoints:
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        # Pose2Sim writes an empty person ({}) where it associated nobody in a frame.
        rows = [np.asarray(person["pose_keypoints_2d"], dtype=np.float32)
                for person in document.get("people", []) if person]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise InvalidDetections(f"{path.parent.name}/{path.name}: not an OpenPose JSON frame ({exc})",
                                source=str(path)) from exc
    people = []
    for row in rows:
        if row.size != 3 * n_keypoints:
            raise InvalidDetections(f"{path.parent.name}/{path.name}: a person has {row.size // 3} keypoints, the "
                                    f"layout has {n_keypoints}", source=str(path))
        keypoints = row.reshape(n_keypoints, 3).copy()
        keypoints[keypoints[:, 2] <= 0, :2] = np.nan
        keypoints[:, 2] = np.clip(keypoints[:, 2], 0.0, 1.0)
        people.append(keypoints)
    if not people:
        return PersonKeypoints.nobody(n_keypoints)
    keypoints = np.stack(people)
    boxes = np.stack([keypoint_box(k) for k in keypoints])
    keep = np.isfinite(boxes).all(axis=1)
    scores = np.array([np.mean(k[:, 2]) for k in keypoints], np.float32)
    return PersonKeypoints(boxes[keep], scores[keep], keypoints[keep])


def read_openpose_camera(folder: str | os.PathLike, layout: str = "BODY_25B") -> np.ndarray:
    """One camera's folder → (F, K, 3) float32 x_px, y_px, confidence (NaN x/y where not detected).

    Raises:
        InvalidDetections: unknown layout, no frame files, a malformed file, a person of another size.
    """
    folder = Path(folder)
    if layout not in LAYOUTS:
        raise InvalidDetections(f"unknown OpenPose layout {layout!r}; known: {sorted(LAYOUTS)}", field="layout")
    if not folder.is_dir():
        raise InvalidDetections(f"{folder}: no such folder of OpenPose JSON files", source=str(folder))
    files = _frame_files(folder)
    if not files:
        raise InvalidDetections(f"{folder.name}: no OpenPose JSON frame files (*.<frame>.json)", source=str(folder))
    n_keypoints = len(LAYOUTS[layout])
    tracker = TargetTracker()
    keypoints = np.full((len(files), n_keypoints, 3), np.nan, np.float32)
    keypoints[..., 2] = 0.0
    for f, path in enumerate(files):
        people = _people(path, n_keypoints)
        choice = tracker.choose(people)
        if choice is not None:
            keypoints[f] = people.keypoints[choice]
    return keypoints


def read_openpose_folders(folders: dict[str, str | os.PathLike], frame_rate: float, layout: str = "BODY_25B",
                          ) -> Detections:
    """{camera: folder} → Detections (C, F, K, 3) with COCO-WholeBody keypoint names where they exist.

    Raises:
        InvalidDetections: see :func:`read_openpose_camera`; cameras with different frame counts.
    """
    per_camera = {camera: read_openpose_camera(folder, layout) for camera, folder in folders.items()}
    counts = {camera: len(k) for camera, k in per_camera.items()}
    if len(set(counts.values())) > 1:
        raise InvalidDetections(f"the cameras' OpenPose folders hold different frame counts: {counts}",
                                frame_counts=counts)
    return Detections(np.stack(list(per_camera.values())), tuple(per_camera), LAYOUTS[layout], frame_rate,
                      {"detector": f"openpose-json:{layout}", "simulated": False})
