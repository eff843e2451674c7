"""Each camera's 2D tracks on its own clock, and their rays at any time of the reference clock
(docs/synchronisation.md).

Camera c's frame n is exposed at ``t = offset_c + n / rate_c`` seconds on the reference camera's clock
(``offset_c``: the exposure time of its frame 0 minus that of the reference camera's frame 0). Cameras may
have different frame counts and rates; the detections ``.npz`` holds them padded with NaN to the longest
camera, with ``metadata["frame_counts"]`` and ``metadata["frame_rates"]`` per camera
(:func:`camera_tracks`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Camera, Rig
from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidDetections


@dataclass(frozen=True, eq=False)
class CameraTrack:
    """One camera's keypoints on its own frame clock.

    Attributes:
        camera: the calibrated camera.
        keypoints: (F_c, K, 3) x_px, y_px, confidence; NaN x/y where not detected.
        frame_rate: the camera's frames per second (its container's, or a fitted rate).
    """

    camera: Camera
    keypoints: np.ndarray
    frame_rate: float

    @property
    def name(self) -> str:
        return self.camera.name

    @property
    def n_frames(self) -> int:
        return self.keypoints.shape[0]

    def duration_s(self) -> float:
        """Time from the first frame to the last, seconds."""
        return (self.n_frames - 1) / self.frame_rate


def camera_timings(detections: Detections) -> tuple[dict[str, int], dict[str, float]]:
    """({camera: frame count}, {camera: frame rate}) of a detections file: ``metadata["frame_counts"]`` and
    ``metadata["frame_rates"]`` where given (cameras of different lengths or rates), else every camera's
    frames and the file's ``frame_rate``.

    Raises:
        InvalidDetections: a count outside [1, F] or a rate that is not positive.
    """
    counts = detections.metadata.get("frame_counts") or {}
    rates = detections.metadata.get("frame_rates") or {}
    frame_counts, frame_rates = {}, {}
    for name in detections.camera_names:
        count = counts.get(name, detections.n_frames)
        rate = rates.get(name, detections.frame_rate)
        if not (isinstance(count, int) and 1 <= count <= detections.n_frames):
            raise InvalidDetections(f"camera {name!r}: frame count {count!r} must be an integer in 1…"
                                    f"{detections.n_frames}", field="frame_counts", camera=name)
        if not (isinstance(rate, int | float) and np.isfinite(rate) and rate > 0):
            raise InvalidDetections(f"camera {name!r}: frame rate {rate!r} must be positive", field="frame_rates",
                                    camera=name)
        frame_counts[name], frame_rates[name] = count, float(rate)
    return frame_counts, frame_rates


def camera_tracks(rig: Rig, detections: Detections) -> list[CameraTrack]:
    """Each camera's tracks (rig order), cut to its own frame count (:func:`camera_timings`).

    Raises:
        InvalidDetections: see ``Detections.for_rig`` and :func:`camera_timings`.
    """
    detections = detections.for_rig(rig)
    counts, rates = camera_timings(detections)
    return [CameraTrack(rig[name], detections.keypoints[c, :counts[name]], rates[name])
            for c, name in enumerate(detections.camera_names)]


def track_rays(track: CameraTrack, min_confidence: float) -> np.ndarray:
    """(F_c, K, 3) unit world directions of a camera's keypoints; NaN where not detected or less confident
    than ``min_confidence``."""
    points = np.array(track.keypoints[..., :2], dtype=np.float64)
    points[~(track.keypoints[..., 2] >= min_confidence)] = np.nan
    return track.camera.rays(points.reshape(-1, 2)).reshape(points.shape[:-1] + (3,))


def frame_positions(times_s: np.ndarray, offset_s: float, frame_rate: float) -> np.ndarray:
    """Fractional frame indices ``u = (t − offset) · rate`` of reference-clock times in a camera, (N,)."""
    return (np.asarray(times_s, dtype=np.float64) - offset_s) * frame_rate


def interpolate_in_time(values: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Per-frame values (F, ...) linearly interpolated at fractional frame positions (N,).

    A position between frames i and i + 1 blends the two; one on a frame (within 1e-6) takes that frame alone;
    one outside [0, F − 1], or next to a missing (NaN) frame, gives NaN: no extrapolation, no gap filling.

    Returns:
        (N, ...) values.
    """
    n_frames = values.shape[0]
    positions = np.asarray(positions, dtype=np.float64)
    inside = (positions >= -1e-6) & (positions <= n_frames - 1 + 1e-6)
    clipped = np.clip(positions, 0.0, n_frames - 1)
    left = np.minimum(np.floor(clipped + 1e-6).astype(int), n_frames - 1)
    weight = clipped - left
    right = np.minimum(left + 1, n_frames - 1)
    shape = (-1,) + (1,) * (values.ndim - 1)
    w = np.clip(weight, 0.0, None).reshape(shape)
    on_frame = (w <= 1e-6)
    blended = np.where(on_frame, values[left], (1 - w) * values[left] + w * values[right])
    blended[~inside] = np.nan
    return blended



def require_synchronous(detections: Detections) -> None:
    """Refuse detections whose cameras have different lengths or rates (they need synchronising first).

    Raises:
        InvalidDetections: naming the cameras' frame counts and rates.
    """
    counts, rates = camera_timings(detections)
    if len(set(counts.values())) > 1 or max(rates.values()) - min(rates.values()) > 1e-3 * min(rates.values()):
        raise InvalidDetections(f"the cameras have different frame counts {counts} or rates {rates}: they were "
                                "not started together; synchronise them first (--sync auto or --sync SYNC.json)",
                                field="frame_counts", frame_counts=counts, frame_rates=rates)
