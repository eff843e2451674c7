"""A trained lab augmenter behind the project's ``Augmenter`` interface (``core.augmentation.base``), beside
OpenCap's: the same gap and segment policy (``core.augmentation.segments``: short gaps filled, each run of
usable frames augmented on its own, NaN elsewhere), the same subject checks, the same labelled result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anatomocap.core.augmentation.base import AugmentedMarkers, marker_sources
from anatomocap.core.augmentation.opencap import check_subject
from anatomocap.core.augmentation.segments import SegmentPolicy, fill_short_gaps, segments
from anatomocap.core.augmenter_training.model import SequenceAugmenterNet
from anatomocap.core.augmenter_training.train import predict_markers
from anatomocap.core.errors import InvalidTrajectories, UnknownMarkers
from anatomocap.core.trajectories import Trajectories


@dataclass(frozen=True, eq=False)
class LabAugmenter:
    """A lab's own augmenter (implements ``core.augmentation.Augmenter``).

    Attributes:
        net: the trained network (eval mode).
        keypoint_names: (K,) its input keypoints (COCO-WholeBody names). marker_names: (M,) its markers.
        rate_hz: the rate it runs at.
        name, sha256: recorded in every output (the checkpoint's name and file checksum).
        policy: gaps and segments, as OpenCap's.
    """

    net: SequenceAugmenterNet
    keypoint_names: tuple[str, ...]
    marker_names: tuple[str, ...]
    rate_hz: float
    name: str
    sha256: str
    policy: SegmentPolicy = field(default_factory=SegmentPolicy)

    def augment(self, keypoints: Trajectories, height_m: float, mass_kg: float) -> AugmentedMarkers:
        """See ``Augmenter.augment``: keypoints (F, K, 3) metres, Z-up world; the detected keypoints then the
        M augmented markers (RRIS40 labels), NaN outside the usable runs.

        Raises:
            UnknownMarkers: an input keypoint is missing (named). InvalidSubject: height or mass.
            InvalidTrajectories: no run of usable frames.
        """
        height, mass = check_subject(height_m, mass_kg)
        missing = [n for n in self.keypoint_names if n not in keypoints.names]
        if missing:
            raise UnknownMarkers(f"the lab augmenter {self.name!r} needs the keypoints {missing}; the input has "
                                 f"{list(keypoints.names)[:30]}", missing=missing, model=self.name)
        time_s = keypoints.time_s
        stacked = keypoints.select(self.keypoint_names).points.reshape(keypoints.n_frames, -1)
        filled = fill_short_gaps(stacked, time_s, self.policy.max_gap_s)
        runs = [run for run in segments(np.isfinite(filled).all(axis=1), time_s, self.policy.min_segment_s)
                if run.stop - run.start >= 2]
        if not runs:
            raise InvalidTrajectories(f"no run of frames has all the keypoints the lab augmenter needs (after "
                                      f"filling gaps up to {self.policy.max_gap_s:g} s)", frames=keypoints.n_frames)
        out = np.full((keypoints.n_frames, len(self.marker_names), 3), np.nan)
        for run in runs:
            block = filled[run].reshape(-1, len(self.keypoint_names), 3)
            out[run] = predict_markers(self.net, self.keypoint_names, block, time_s[run], height, mass,
                                       self.rate_hz)
        detected = [n for n in keypoints.names if n not in self.marker_names]
        sources = {**{n: "detected" for n in detected}, **{n: "augmented" for n in self.marker_names}}
        metadata = {**keypoints.metadata, "marker_sources": marker_sources(self.name, self.sha256, sources)}
        points = np.concatenate([keypoints.select(detected).points, out], axis=1)
        markers = Trajectories(points, tuple(detected) + self.marker_names, keypoints.frame_rate, time_s, metadata)
        details = {"kind": "lab-augmenter", "segments": [[r.start, r.stop] for r in runs],
                   "rate_hz": self.rate_hz, "policy": self.policy.to_dict()}
        return AugmentedMarkers(markers=markers, sources=sources, model=self.name, sha256=self.sha256,
                                details=details)

