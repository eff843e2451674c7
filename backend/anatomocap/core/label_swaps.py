"""Label swaps in marker-based recordings: a lateral/medial pair whose labels are exchanged part-way through.

Labelling in the mocap software (QTM, Nexus) can exchange the labels of two nearby markers after a gap or a
close pass: the positions are right and the names wrong, from one frame on. ``biobuddy-right-hip.c3d`` has
its right femoral epicondyles (RFLE, RFME) exchanged from frame 732 to its end. Training a lab's augmenter on
such a recording, or measuring against it, mixes the two places.

A pair's frames are cut into blocks wherever the labels may have changed hands: where either marker is missing,
or where each of the two is nearer the other's previous position than its own (a swap between consecutive
frames). A block is exchanged when, in most of its frames, the lateral marker lies nearer the body's midline
than the medial one, along the pelvis's left-right axis (LASIS → RASIS). Knees and ankles only: at the
elbow and wrist the order along that axis flips with ordinary arm postures (arms folded, forearm pronated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.trajectories import Trajectories

#: (lateral, medial) RRIS40 pairs whose left-right order relative to the pelvis holds in any posture.
PAIRS: tuple[tuple[str, str], ...] = (("RFLE", "RFME"), ("LFLE", "LFME"), ("RFAL", "RTAM"), ("LFAL", "LTAM"))

#: A frame-to-frame exchange is taken when crossing the labels shortens the two markers' paths to this fraction.
CROSSING_RATIO = 0.5


@dataclass(frozen=True)
class LabelSwap:
    """Frames ``start`` to ``stop - 1`` of a recording where ``lateral`` and ``medial`` carry each other's label."""

    lateral: str
    medial: str
    start: int
    stop: int

    def describe(self) -> str:
        return f"{self.lateral} and {self.medial} exchanged in frames {self.start}–{self.stop - 1}"


def _blocks(lateral: np.ndarray, medial: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) runs of frames where both (F, 3) markers are present, cut where they cross."""
    present = np.isfinite(lateral).all(axis=1) & np.isfinite(medial).all(axis=1)
    own = np.linalg.norm(lateral[1:] - lateral[:-1], axis=1) + np.linalg.norm(medial[1:] - medial[:-1], axis=1)
    crossed = np.linalg.norm(lateral[1:] - medial[:-1], axis=1) + np.linalg.norm(medial[1:] - lateral[:-1], axis=1)
    cut = np.zeros(len(present), dtype=bool)
    cut[1:] = crossed < CROSSING_RATIO * own
    blocks, start = [], None
    for frame in range(len(present)):
        if start is not None and (not present[frame] or cut[frame]):
            blocks.append((start, frame))
            start = None
        if start is None and present[frame]:
            start = frame
    if start is not None:
        blocks.append((start, len(present)))
    return blocks


def find_label_swaps(markers: Trajectories) -> list[LabelSwap]:
    """The blocks of frames where a pair of :data:`PAIRS` is exchanged (module docstring).

    Args:
        markers: (F, K, 3) RRIS40-named positions, metres; pairs or pelvis markers that are absent are not checked.

    Returns:
        The swaps, by pair then frame; empty for a clean recording.
    """
    names = set(markers.names)
    if not {"RASIS", "LASIS"} <= names:
        return []
    right = markers.marker("RASIS") - markers.marker("LASIS")
    axis = right / np.linalg.norm(right, axis=1, keepdims=True)
    swaps = []
    for lateral_name, medial_name in PAIRS:
        if not {lateral_name, medial_name} <= names:
            continue
        lateral, medial = markers.marker(lateral_name), markers.marker(medial_name)
        outward = 1.0 if lateral_name.startswith("R") else -1.0
        with np.errstate(invalid="ignore"):
            reach = outward * np.einsum("fi,fi->f", lateral - medial, axis)
        for start, stop in _blocks(lateral, medial):
            block = reach[start:stop]
            block = block[np.isfinite(block)]
            if block.size and np.count_nonzero(block < 0) > block.size / 2:
                swaps.append(LabelSwap(lateral_name, medial_name, start, stop))
    return swaps


def repair_label_swaps(markers: Trajectories) -> tuple[Trajectories, list[LabelSwap]]:
    """``markers`` with every swap of :func:`find_label_swaps` exchanged back, and the swaps repaired."""
    swaps = find_label_swaps(markers)
    if not swaps:
        return markers, swaps
    points = markers.points.copy()
    for swap in swaps:
        lateral, medial = markers.index(swap.lateral), markers.index(swap.medial)
        points[swap.start:swap.stop, [lateral, medial]] = points[swap.start:swap.stop, [medial, lateral]]
    return markers.with_points(points), swaps
