"""Simulated scenes whose cameras were not started together (docs/synchronisation.md's benchmark).

Each camera is simulated by ``scene.simulate_scene`` with its own trigger delay (and, optionally, its own frame
rate), so that its frame n is exposed at ``delay_c + n / rate_c`` after the recording's first sample; only
that camera's view of each simulation is kept. The cameras' detections are padded with NaN to the longest,
with their ``frame_counts`` and ``frame_rates`` in the metadata, as the detect stage writes cameras of
different lengths.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.detections import Detections
from anatomocap.core.synthetic.corruption import CorruptionModel
from anatomocap.core.synthetic.scene import simulate_scene
from anatomocap.core.trajectories import Trajectories


@dataclass(frozen=True, eq=False)
class UnsynchronisedScene:
    """Attributes:
        detections: (C, F_max, K, 3), NaN-padded; ``metadata``: ``frame_counts``, ``frame_rates``,
            ``true_offsets_s``, ``simulated: True``.
        ground_truth: the markers at the reference (first) camera's frame times.
        offsets_s: {camera: the true offset against the first camera, seconds}.
    """

    detections: Detections
    ground_truth: Trajectories
    offsets_s: dict[str, float]


def simulate_unsynchronised_scene(ground_truth: Trajectories, rig: Rig, corruption: CorruptionModel, seed: int, *,
                                  delays_s: Mapping[str, float], frame_rate: float = 50.0,
                                  frame_rates: Mapping[str, float] | None = None) -> UnsynchronisedScene:
    """A scene with per-camera start delays (≥ 0, seconds) and optionally per-camera frame rates.

    Camera c's corruption is drawn with seed ``seed + c``. The reference is the rig's first camera; the true
    offset of camera c is ``delays_s[c] − delays_s[first]``.

    Raises:
        InvalidConfig, InvalidTrajectories, UnknownMarkers: see ``simulate_scene``.
    """
    rates = {name: float((frame_rates or {}).get(name, frame_rate)) for name in rig.names}
    views, truth = [], None
    for c, name in enumerate(rig.names):
        scene = simulate_scene(ground_truth, rig, corruption, seed + c, frame_rate=rates[name],
                               trigger_delay_s=float(delays_s.get(name, 0.0)))
        views.append(scene.detections.keypoints[c])
        truth = scene.ground_truth if c == 0 else truth
        keypoint_names, metadata = scene.detections.keypoint_names, scene.detections.metadata
    longest = max(v.shape[0] for v in views)
    keypoints = np.full((len(views), longest) + views[0].shape[1:], np.nan, dtype=np.float32)
    for c, view in enumerate(views):
        keypoints[c, :view.shape[0]] = view
    first = rig.names[0]
    offsets = {name: float(delays_s.get(name, 0.0)) - float(delays_s.get(first, 0.0)) for name in rig.names}
    metadata = {**metadata, "frame_counts": {n: int(v.shape[0]) for n, v in zip(rig.names, views, strict=True)},
                "frame_rates": rates, "true_offsets_s": offsets, "trigger_delays_s": dict(delays_s)}
    detections = Detections(keypoints, rig.names, keypoint_names, rates[first], metadata)
    return UnsynchronisedScene(detections, truth, offsets)
