"""Training recordings from marker-based trials: the lab's markers as targets, the wild keypoints synthesised
from them as inputs (``core.synthetic.wild_keypoints``, the same synthesis as the augmentation benchmark)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.augmenter_training.train import TrainingRecording
from anatomocap.core.errors import InvalidDataset, UnknownMarkers
from anatomocap.core.markerset import RRIS40_LABELS, WILD_JOINT_CENTRES
from anatomocap.core.synthetic.wild_keypoints import WILD_KEYPOINT_INPUTS, wild_keypoints
from anatomocap.core.trajectories import Trajectories

#: The augmenter's inputs: the 12 joint keypoints, the heels and the big toes — what every video detector of the
#: project gives (MediaPipe has no small toes; OpenCap's augmenter derives them). OpenCap's two models take
#: about the same information (neck, shoulders, elbows, wrists, hips, knees, ankles, heels, toes).
INPUT_KEYPOINTS: tuple[str, ...] = WILD_JOINT_CENTRES + ("left_big_toe", "left_heel", "right_big_toe", "right_heel")

#: Height of the vertex above the eyebrow markers (RHEAD/LHEAD), m: the forehead-to-vertex distance of an
#: adult head is about 0.11–0.13 m (a stated approximation for recordings without a height).
VERTEX_ABOVE_BROW_M = 0.12


#: Acromion height as a share of stature (Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed.,
#: Fig. 4.1, after Drillis & Contini 1966): 0.818.
ACROMION_HEIGHT_SHARE = 0.818

_FEET = ("RFCC", "LFCC", "RFMT1", "LFMT1", "RFMT5", "LFMT5", "RFAL", "LFAL")


def estimate_height_m(markers: Trajectories) -> float:
    """The subject's standing height from a Z-up recording, for recordings that do not come with it.

    The median over frames of the eyebrow (or temple) markers' height above the lowest foot marker plus
    :data:`VERTEX_ABOVE_BROW_M`; without head markers, the acromion markers' height over
    :data:`ACROMION_HEIGHT_SHARE`. An approximation of a few centimetres: give the height where it is known.

    Raises:
        InvalidDataset: neither head nor acromion markers, or no foot marker (give the height instead).
    """
    def level(names: Sequence[str]) -> np.ndarray | None:
        present = [n for n in names if n in markers.names and np.isfinite(markers.marker(n)).any()]
        return np.nanmean(np.stack([markers.marker(n)[:, 2] for n in present]), axis=0) if present else None

    feet = [n for n in _FEET if n in markers.names and np.isfinite(markers.marker(n)).any()]
    head, acromia = level(("RHEAD", "LHEAD")), level(("RACR", "LACR"))
    if head is None:
        head = level(("RTEMP", "LTEMP"))
    if not feet or (head is None and acromia is None):
        raise InvalidDataset("the height cannot be estimated from this recording (it needs head or acromion "
                             "markers and foot markers): give the subject's height", needs=["RHEAD", "RACR", "RFCC"])
    floor_z = np.nanmin(np.stack([markers.marker(n)[:, 2] for n in feet]))
    height = (float(np.nanmedian(head - floor_z)) + VERTEX_ABOVE_BROW_M if head is not None
              else float(np.nanmedian(acromia - floor_z)) / ACROMION_HEIGHT_SHARE)
    if not np.isfinite(height) or not 1.0 < height < 2.3:
        raise InvalidDataset(f"the estimated height {height:.2f} m is implausible: give the subject's height",
                             estimated_height_m=height)
    return height


def lab_marker_names(recordings: Sequence[Trajectories]) -> tuple[str, ...]:
    """The RRIS40 markers any of the recordings has (in RRIS40 order): the lab augmenter's outputs."""
    present = {name for r in recordings for k, name in enumerate(r.names) if np.isfinite(r.points[:, k]).any()}
    return tuple(name for name in RRIS40_LABELS if name in present)


def training_recording(name: str, markers: Trajectories, marker_names: Sequence[str], height_m: float,
                       mass_kg: float, keypoint_names: Sequence[str] = INPUT_KEYPOINTS) -> TrainingRecording:
    """One recording ready for training.

    Args:
        name: for messages (the file name).
        markers: RRIS40-labelled markers, metres, Z up.
        marker_names: the augmenter's outputs (absent ones are NaN targets, left out of the loss).

    Raises:
        UnknownMarkers: the recording lacks markers the input keypoints are made from (named, with the keypoint
            that needs each).
    """
    wild = wild_keypoints(markers)
    absent = {k: v for k, v in wild.metadata["wild_keypoints"]["absent"].items() if k in keypoint_names}
    if absent:
        needed = sorted({label for labels in absent.values() for label in labels})
        raise UnknownMarkers(f"{name}: the recording lacks the markers {needed} that the augmenter's input "
                             f"keypoints {sorted(absent)} are made from", source=name, missing=needed,
                             keypoints=sorted(absent))
    keypoints = wild.select(keypoint_names).points
    missing_inputs = sorted({label for k in keypoint_names for label in WILD_KEYPOINT_INPUTS[k]
                             if not np.isfinite(markers.marker(label)).any()})
    if missing_inputs:
        raise UnknownMarkers(f"{name}: the markers {missing_inputs} are empty in every frame", source=name,
                             missing=missing_inputs)
    targets = markers.select(marker_names, allow_missing=True).points
    return TrainingRecording(name, keypoints, targets, markers.time_s, float(height_m), float(mass_kg))
