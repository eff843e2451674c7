"""A lab's own placement as a residual on top of a base augmenter (OpenCap's LSTM v0.3).

The base runs first, as it does without a lab model; then every marker the lab corrects is moved by a fixed
vector in the frame of the segment that carries it (``segment_frames``):

    marker_f = base_f + R_f c,    R_f = world_from_segment in frame f,  c (3,) metres, in the segment's frame,

so the correction turns with the thigh, the foot or the forearm and transfers to motions the lab never
recorded. Every c starts at zero (the lab model is then exactly the base) and is learnt, bounded and pulled
toward zero, by ``train.train_residual``. Markers the lab does not correct, and the base's markers the lab
has no counterpart for (thigh and shank clusters, OpenCap's hip centres), are the base's own.

A correction is valid only on the base it was learnt on: :class:`ResidualAugmenter` refuses another base
(name or checksum) and a correction of a marker the base does not give.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anatomocap.core.augmentation.base import AugmentedMarkers, Augmenter, marker_sources
from anatomocap.core.augmentation.segments import SegmentPolicy, fill_short_gaps
from anatomocap.core.augmenter_training.segment_frames import (
    FRAME_DEFINITIONS,
    FRAME_KEYPOINTS,
    MARKER_SEGMENTS,
    segment_frames,
)
from anatomocap.core.errors import InvalidAugmenterModel, UnknownMarkers
from anatomocap.core.trajectories import Trajectories

#: The world's up direction (every recording and trial is Z up: ``core.vertical.to_z_up``).
UP_WORLD = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class ResidualCorrection:
    """The lab's correction of a base augmenter's markers.

    Attributes:
        marker_names: (M,) the corrected markers (RRIS40 labels, keys of ``MARKER_SEGMENTS``).
        offsets_m: (M, 3) metres, each marker's correction in its segment's frame (x, y, z columns of
            ``segment_frames``).
        base_name, base_sha256: the augmenter it was learnt on top of.
        frames: the segment frame definition the offsets are in (``segment_frames.FRAME_DEFINITIONS``): a
            correction is only ever applied in the frames it was learnt in.

    Raises:
        InvalidAugmenterModel: a marker without a segment, offsets of another shape or not finite, an unknown
            frame definition.
    """

    marker_names: tuple[str, ...]
    offsets_m: np.ndarray
    base_name: str
    base_sha256: str
    frames: str = "trunk-x"

    def __post_init__(self) -> None:
        if self.frames not in FRAME_DEFINITIONS:
            raise InvalidAugmenterModel(f"the lab correction's segment frames {self.frames!r} are none of "
                                        f"{list(FRAME_DEFINITIONS)}", frames=self.frames)
        unknown = [n for n in self.marker_names if n not in MARKER_SEGMENTS]
        if unknown:
            raise InvalidAugmenterModel(f"the lab correction names markers no segment carries: {unknown} (known: "
                                        f"{sorted(MARKER_SEGMENTS)})", markers=unknown)
        offsets = np.asarray(self.offsets_m, dtype=np.float64)
        if offsets.shape != (len(self.marker_names), 3) or not np.isfinite(offsets).all():
            raise InvalidAugmenterModel(f"the lab correction needs finite ({len(self.marker_names)}, 3) offsets, "
                                        f"got shape {offsets.shape}")
        object.__setattr__(self, "offsets_m", offsets)

    @classmethod
    def zero(cls, marker_names, base: Augmenter, frames: str = "trunk-x") -> ResidualCorrection:
        """No correction at all: the lab model is exactly ``base``."""
        return cls(tuple(marker_names), np.zeros((len(marker_names), 3)), base.name, base.sha256, frames)


def marker_rotations(keypoints: np.ndarray, keypoint_names, marker_names, frames: str = "trunk-x") -> np.ndarray:
    """(F, M, 3, 3) world_from_segment of each marker's segment per frame, NaN where undefined.

    Args:
        keypoints: (F, K, 3) metres, Z up. keypoint_names: (K,) with :data:`FRAME_KEYPOINTS` among them.
        marker_names: (M,) keys of ``MARKER_SEGMENTS``.
        frames: the frame definition (``segment_frames.FRAME_DEFINITIONS``).
    """
    frames = segment_frames(keypoints, keypoint_names, UP_WORLD, frames)
    return np.stack([frames[MARKER_SEGMENTS[name]] for name in marker_names], axis=1)


def corrected(base_m: np.ndarray, rotations: np.ndarray, offsets_m: np.ndarray) -> np.ndarray:
    """(F, M, 3) base markers plus each offset turned into the world; the base's own where a frame is NaN.

    Args:
        base_m: (F, M, 3) metres. rotations: (F, M, 3, 3) (:func:`marker_rotations`). offsets_m: (M, 3).
    """
    moved = base_m + np.einsum("fmij,mj->fmi", rotations, offsets_m)
    return np.where(np.isfinite(rotations).all(axis=(2, 3))[..., None], moved, base_m)


@dataclass(frozen=True, eq=False)
class ResidualAugmenter:
    """A lab augmenter: ``base`` then the lab's correction (implements ``core.augmentation.Augmenter``).

    Attributes:
        base: the augmenter the correction was learnt on (its name and SHA-256 must match the correction's).
        correction: the lab's offsets.
        name, sha256: recorded in every output (the checkpoint's name and file checksum).
        policy: the gaps filled in the keypoints the segment frames are made from (the base's own policy).

    Raises:
        InvalidAugmenterModel: the correction was learnt on another base (both named), or corrects markers the
            base does not give (another marker set; named).
    """

    base: Augmenter
    correction: ResidualCorrection
    name: str
    sha256: str
    policy: SegmentPolicy = field(default_factory=SegmentPolicy)

    def __post_init__(self) -> None:
        c = self.correction
        if (c.base_name, c.base_sha256) != (self.base.name, self.base.sha256):
            raise InvalidAugmenterModel(
                f"the lab augmenter {self.name!r} is a residual on top of {c.base_name} (sha256 "
                f"{c.base_sha256[:12]}…), not of the installed {self.base.name} (sha256 {self.base.sha256[:12]}…): "
                "retrain it on this base", base=c.base_name, base_sha256=c.base_sha256,
                installed=self.base.name, installed_sha256=self.base.sha256)
        absent = [n for n in c.marker_names if n not in self.base.marker_names]
        if absent:
            raise InvalidAugmenterModel(f"the lab augmenter {self.name!r} corrects markers that {self.base.name} "
                                        f"does not give: {absent} (another marker set)", markers=absent)

    @property
    def marker_names(self) -> tuple[str, ...]:
        return self.base.marker_names

    def augment(self, keypoints: Trajectories, height_m: float, mass_kg: float) -> AugmentedMarkers:
        """See ``Augmenter.augment``: the base's markers, the lab's corrected in place.

        Raises:
            UnknownMarkers: a keypoint the base or the segment frames need is missing (named).
            InvalidSubject, InvalidTrajectories: as the base.
        """
        missing = [n for n in FRAME_KEYPOINTS if n not in keypoints.names]
        if missing:
            raise UnknownMarkers(f"the lab augmenter {self.name!r} needs the keypoints {missing}; the input has "
                                 f"{list(keypoints.names)[:30]}", missing=missing, model=self.name)
        result = self.base.augment(keypoints, height_m, mass_kg)
        names = self.correction.marker_names
        stacked = keypoints.select(FRAME_KEYPOINTS).points.reshape(keypoints.n_frames, -1)
        filled = fill_short_gaps(stacked, keypoints.time_s, self.policy.max_gap_s).reshape(-1, len(FRAME_KEYPOINTS), 3)
        rotations = marker_rotations(filled, FRAME_KEYPOINTS, names, self.correction.frames)
        index = [result.markers.index(n) for n in names]
        points = result.markers.points.copy()
        points[:, index] = corrected(points[:, index], rotations, self.correction.offsets_m)
        uncorrected = int((~np.isfinite(rotations).all(axis=(2, 3)) & np.isfinite(points[:, index]).all(axis=2))
                          .any(axis=1).sum())
        metadata = {**result.markers.metadata,
                    "marker_sources": marker_sources(self.name, self.sha256, result.sources, result.approximate)}
        markers = Trajectories(points, result.markers.names, result.markers.frame_rate, result.markers.time_s,
                               metadata)
        details = {**result.details, "kind": "residual", "base": {"name": self.base.name, "sha256": self.base.sha256},
                   "corrected": list(names), "segment_frames": self.correction.frames,
                   "frames_without_segment_frame": uncorrected}
        return AugmentedMarkers(markers=markers, sources=result.sources, model=self.name, sha256=self.sha256,
                                approximate=result.approximate, details=details)
