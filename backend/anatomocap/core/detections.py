"""2D detections of a trial (the ``.npz`` contract of DESIGN.md) and their validation."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.errors import InvalidDetections


@dataclass(frozen=True, eq=False)
class Detections:
    """Per-camera, per-frame 2D keypoints with confidences.

    Attributes:
        keypoints: (C, F, K, 3) float32: x_px, y_px, confidence in [0, 1]; NaN x/y where not detected.
        camera_names: (C,) names matching the calibration's cameras.
        keypoint_names: (K,) keypoint names (RRIS40 labels, wild keypoint names, ...).
        frame_rate: video frames per second.
        metadata: provenance (detector, ``simulated: True``, ...).

    Raises:
        InvalidDetections: wrong shapes, duplicate names, confidences NaN where x/y are given or outside
            [0, 1], infinite coordinates, no frames, non-positive frame rate.
    """

    keypoints: np.ndarray
    camera_names: tuple[str, ...]
    keypoint_names: tuple[str, ...]
    frame_rate: float
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        keypoints = np.asarray(self.keypoints, dtype=np.float32)
        cameras = tuple(str(n) for n in self.camera_names)
        names = tuple(str(n) for n in self.keypoint_names)
        if keypoints.ndim != 4 or keypoints.shape[3] != 3:
            raise InvalidDetections(
                f"keypoints must be (cameras, frames, keypoints, 3) = x_px, y_px, confidence; got shape "
                f"{keypoints.shape}", field="keypoints", shape=list(keypoints.shape))
        n_cameras, n_frames, n_keypoints, _ = keypoints.shape
        if n_cameras != len(cameras):
            raise InvalidDetections(f"keypoints has {n_cameras} cameras but camera_names has {len(cameras)}",
                                    field="camera_names", cameras=list(cameras))
        if n_keypoints != len(names):
            raise InvalidDetections(f"keypoints has {n_keypoints} keypoints but keypoint_names has "
                                    f"{len(names)}", field="keypoint_names")
        if n_frames == 0:
            raise InvalidDetections("the trial is empty: detections have no frames", field="keypoints")
        for what, values in (("camera_names", cameras), ("keypoint_names", names)):
            duplicates = sorted({n for n in values if values.count(n) > 1})
            if duplicates:
                raise InvalidDetections(f"duplicate {what}: {duplicates}", field=what, duplicates=duplicates)
        confidence = keypoints[..., 2]
        finite = np.isfinite(keypoints)  # one pass over the contiguous array; x and y read from it
        seen = finite[..., 0] & finite[..., 1]
        if not seen.all() and np.isinf(keypoints[..., :2][~seen]).any():
            raise InvalidDetections("keypoint coordinates contain infinity", field="keypoints")
        half_seen = finite[..., 0] ^ finite[..., 1]
        if half_seen.any():
            c, f, k = np.argwhere(half_seen)[0]
            raise InvalidDetections(
                f"keypoint {names[k]!r} in camera {cameras[c]!r}, frame {f} has only one of x, y",
                field="keypoints", camera=cameras[c], frame=int(f), keypoint=names[k])
        bad = seen & ~((confidence >= 0) & (confidence <= 1))
        if bad.any():
            c, f, k = np.argwhere(bad)[0]
            raise InvalidDetections(
                f"{int(bad.sum())} confidence(s) are NaN or outside [0, 1], first: {confidence[c, f, k]} for "
                f"{names[k]!r} in camera {cameras[c]!r}, frame {f}",
                field="keypoints", camera=cameras[c], frame=int(f), keypoint=names[k], count=int(bad.sum()))
        rate = float(self.frame_rate)
        if not np.isfinite(rate) or rate <= 0:
            raise InvalidDetections(f"frame_rate must be positive, got {self.frame_rate}", field="frame_rate")
        keypoints.setflags(write=False)
        object.__setattr__(self, "keypoints", keypoints)
        object.__setattr__(self, "camera_names", cameras)
        object.__setattr__(self, "keypoint_names", names)
        object.__setattr__(self, "frame_rate", rate)

    @property
    def n_frames(self) -> int:
        return self.keypoints.shape[1]

    def for_rig(self, rig: Rig) -> Detections:
        """These detections with cameras in the rig's order (themselves when they are in it already).

        Raises:
            InvalidDetections: a detection camera the calibration lacks, or fewer than two shared cameras.
        """
        unknown = [n for n in self.camera_names if n not in rig.names]
        if unknown:
            raise InvalidDetections(
                f"detections name cameras the calibration lacks: {unknown}; calibration has {list(rig.names)}",
                field="camera_names", unknown=unknown, calibration_cameras=list(rig.names))
        order = [self.camera_names.index(n) for n in rig.names if n in self.camera_names]
        if len(order) < 2:
            raise InvalidDetections("fewer than two cameras of the calibration have detections",
                                    field="camera_names", cameras=list(self.camera_names))
        if order == list(range(len(self.camera_names))):
            return self  # already in the rig's order (validated once, immutable)
        return Detections(self.keypoints[order], tuple(self.camera_names[i] for i in order),
                          self.keypoint_names, self.frame_rate, dict(self.metadata))

    def select_keypoints(self, names: Sequence[str]) -> Detections:
        """Only these keypoints (those present), in this order."""
        keep = [self.keypoint_names.index(n) for n in names if n in self.keypoint_names]
        return Detections(self.keypoints[:, :, keep], self.camera_names,
                          tuple(self.keypoint_names[i] for i in keep), self.frame_rate, dict(self.metadata))
