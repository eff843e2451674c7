"""Benchmark scenes: ground-truth markers seen by a virtual rig through a simulated 2D detector.

``simulate_scene`` follows the paper's training-data projection (§III-B.1, ALGORITHMS.md §5 and §7): the
marker-based trajectories are interpolated to each video frame's mid-exposure time and projected into every
camera; points inside the image are what a perfect detector would report. The detector's errors then come
from ``corruption.corrupt_with_events``, with a self-occlusion score that makes wrong guesses likelier for
landmarks that face away from a camera, and the limbs (``LIMBS``) that it inverts as a whole.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.detections import Detections
from anatomocap.core.errors import InvalidConfig, InvalidTrajectories, UnknownMarkers
from anatomocap.core.markerset import RRIS40_LABELS, left_right_pairs, mirror, segments
from anatomocap.core.synthetic.corruption import CorruptionModel, corrupt_with_events
from anatomocap.core.synthetic.rig import fit_ring_rig, inside_image
from anatomocap.core.timing import mid_exposure_times, resample
from anatomocap.core.trajectories import Trajectories


def _inside_references() -> dict[str, tuple[str, ...]]:
    """For each RRIS40 marker, the landmarks whose mean lies inside the body behind it."""
    table = {label: ("RTEMP", "RHEAD", "LHEAD", "LTEMP") for label in ("RTEMP", "RHEAD", "LHEAD", "LTEMP")}
    table.update({label: ("STER", "XPRO", "C7", "T10") for label in ("STER", "XPRO", "C7", "T10")})
    table.update({label: ("RASIS", "LASIS", "LPSIS", "RPSIS") for label in ("RASIS", "LASIS", "LPSIS", "RPSIS")})
    for s in "RL":
        table[s + "ACR"] = ("STER", "XPRO", "C7", "T10")
        for pair in (("HLE", "HME"), ("RSP", "USP"), ("FLE", "FME"), ("TAM", "FAL")):
            for code in pair:
                table[s + code] = (s + pair[0], s + pair[1])
        table[s + "CAP"] = table[s + "HMC2"] = (s + "RSP", s + "USP")
        table[s + "FCC"] = (s + "FMT1", s + "FMT5")
        table[s + "FMT1"] = (s + "FMT5", s + "FCC")
        table[s + "FMT5"] = (s + "FMT1", s + "FCC")
    return table


#: Reference points of the self-occlusion score: a marker's outward direction is from the mean of these
#: landmarks (its segment's inside: the pair partner's midpoint for epicondyles, malleoli and styloids, the
#: group's centroid for head, trunk and pelvis, the other foot markers for the foot) to the marker.
INSIDE_REFERENCES: dict[str, tuple[str, ...]] = _inside_references()


def _limbs() -> dict[str, tuple[str, ...]]:
    """The right side of each limb, by RRIS40 body segment (``markerset.segments``)."""
    by_segment = segments()
    leg = tuple(label for part in ("knee", "ankle", "heel", "foot") for label in by_segment[f"right {part}"])
    arm = tuple(label for part in ("elbow", "wrist", "hand") for label in by_segment[f"right {part}"])
    head = tuple(label for label in by_segment["head"] if label.startswith("R"))
    wild_leg = ("right_knee", "right_ankle", "right_heel", "right_big_toe", "right_small_toe")
    wild_arm = ("right_elbow", "right_wrist", "right_forefinger1", "right_pinky_finger1")
    return {"leg": leg + wild_leg, "arm": arm + wild_arm, "head": head + ("right_eye", "right_ear")}


#: The limbs a 2D detector inverts as a whole, by their right-side RRIS40 labels (the left side is the
#: mirror): the leg below the hip — FLE, FME, TAM, FAL, FCC, FMT1, FMT5 (knee, ankle, heel, foot); the free
#: arm — HLE, HME, RSP, USP, CAP, HMC2 (elbow, wrist, hand); the head's side — TEMP, HEAD (temple, eyebrow).
#: The wild keypoints (COCO-WholeBody names, ``wild_keypoints``) of the same limbs go with them: knee, ankle,
#: heel and toes with the leg; elbow, wrist and finger MCPs with the arm; eye and ear with the head.
#: Not in any limb: the pelvis (ASIS, PSIS) and the acromion. They sit on the pelvis and the trunk, which do
#: not swing past each other as the free legs and arms do, and whose left and right the detector reads from
#: the whole torso and the face; their pairs swap only on their own (``pair_swap_rate_hz``).
LIMBS: dict[str, tuple[str, ...]] = _limbs()


def limb_groups(labels: Sequence[str]) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """Index groups of ``LIMBS`` for ``corruption.corrupt_with_events(limbs=...)``.

    Args:
        labels: K keypoint labels.

    Returns:
        For each side pair of each limb (right leg / left leg, right arm / left arm, head), the indices of its
        right-side markers and of their mirrors, in the same order, over the markers whose mirror is also in
        ``labels``; limbs with none of them are left out.
    """
    index = {label: k for k, label in enumerate(labels)}
    groups = []
    for right in LIMBS.values():
        present = [label for label in right if label in index and mirror(label) in index]
        if present:
            groups.append((tuple(index[label] for label in present),
                           tuple(index[mirror(label)] for label in present)))
    return groups


def self_occlusion(points_world: np.ndarray, names: Sequence[str], centers_world: np.ndarray) -> np.ndarray:
    """How much each marker faces away from each camera, in [0, 1].

    The score is ``max(0, −n·v)`` with n the marker's unit outward direction (from the mean of its
    ``INSIDE_REFERENCES`` to the marker) and v the unit direction from the marker to the camera centre: 0 for
    a marker facing the camera or seen edge-on, 1 for one facing straight away. Occlusion by other body
    parts is not modelled.

    Args:
        points_world: (F, K, 3) metres.
        names: K marker labels; markers without a reference (not RRIS40) score 0.
        centers_world: (C, 3) camera centres, metres.

    Returns:
        (C, F, K) scores; 0 where the marker or all its references are missing.
    """
    points = np.asarray(points_world, dtype=np.float64)
    centers = np.asarray(centers_world, dtype=np.float64).reshape(-1, 3)
    index = {name: k for k, name in enumerate(names)}
    inside = np.full(points.shape, np.nan)
    for k, name in enumerate(names):
        members = [index[m] for m in INSIDE_REFERENCES.get(name, ()) if m in index and m != name]
        if members:
            reference = points[:, members]
            counts = np.isfinite(reference[..., 0]).sum(axis=1)
            total = np.nansum(reference, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                inside[:, k] = np.where(counts[:, None] > 0, total / counts[:, None], np.nan)
    outward = points - inside
    length = np.linalg.norm(outward, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        outward = np.where(length > 1e-9, outward / length, np.nan)
        to_camera = centers[:, None, None, :] - points[None]
        to_camera /= np.linalg.norm(to_camera, axis=-1, keepdims=True)
        facing = np.einsum("fkd,cfkd->cfk", outward, to_camera)
    return np.nan_to_num(np.clip(-facing, 0.0, 1.0), nan=0.0)


@dataclass(frozen=True, eq=False)
class Scene:
    """A simulated trial: rig, detections and the truth they came from.

    Attributes:
        rig: the C cameras.
        detections: (C, F, K) simulated detections, cameras in rig order, keypoints = ``ground_truth.names``;
            ``metadata`` has ``simulated: True``, the corruption parameters, the seed or generator state, the
            timing, and the ground truth's scalar metadata (source, generator parameters).
        ground_truth: the K markers at each video frame's mid-exposure time (F frames, the video rate; NaN
            where either neighbouring mocap sample is missing or the time is outside the recording).
        true_px: (C, F, K, 2) exact projections of ``ground_truth`` (NaN behind a camera or where missing).
        visible: (C, F, K) the true point is inside the image.
        occlusion: (C, F, K) self-occlusion scores (``self_occlusion``).
        events: (C, F, K) ``corruption.Event`` codes: what the detector did to each keypoint.
    """

    rig: Rig
    detections: Detections
    ground_truth: Trajectories
    true_px: np.ndarray
    visible: np.ndarray
    occlusion: np.ndarray
    events: np.ndarray


def simulate_scene(ground_truth: Trajectories, rig: Rig | None, corruption: CorruptionModel,
                   rng: np.random.Generator | int, *, frame_rate: float = 50.0, trigger_delay_s: float = 0.0,
                   exposure_s: float = 0.0039, markers: Sequence[str] | None = None) -> Scene:
    """Simulate what a rig's cameras and detector would report for a marker-based recording.

    Video frame k is exposed around ``t_0 + k/frame_rate + trigger_delay_s + exposure_s/2``, with t_0 the
    first mocap sample time (the video is triggered with the mocap's first sample); frames run while that
    time lies within the recording. Ground-truth gaps (NaN) give undetected keypoints.

    Args:
        ground_truth: marker-based trajectories (metres, Z up), e.g. a Qualisys TSV or ``procedural_walk``.
        rig: the cameras; None fits an 8-camera ring to the motion (``rig.fit_ring_rig``).
        corruption: the detector error model (``CorruptionModel.default()``, ``.clean()``, ...).
        rng: generator or seed; the same state gives the same scene.
        frame_rate: video frames per second (the paper's cameras: 50).
        trigger_delay_s: trigger to exposure start, seconds.
        exposure_s: exposure time, seconds (the paper: 3.888 ms for people).
        markers: labels to simulate, in this order; default the RRIS40 labels present in the ground truth,
            in RRIS40 order.

    Returns:
        The scene.

    Raises:
        UnknownMarkers: requested markers absent from the ground truth, or no RRIS40 marker in it.
        InvalidTrajectories: a recording shorter than one video frame.
        InvalidConfig: a non-positive frame rate, a negative delay or exposure.
    """
    if not (np.isfinite(frame_rate) and frame_rate > 0):
        raise InvalidConfig(f"video frame_rate must be positive, got {frame_rate}", field="frame_rate")
    if markers is None:
        markers = [label for label in RRIS40_LABELS if label in ground_truth.names]
        if not markers:
            raise UnknownMarkers("the ground truth has none of the RRIS40 markers",
                                 unknown=list(ground_truth.names)[:20])
    markers = list(markers)
    selected = ground_truth.select(markers)
    start_s, end_s = float(selected.time_s[0]), float(selected.time_s[-1])
    offset_s = float(trigger_delay_s) + 0.5 * float(exposure_s)
    n_frames = int(np.floor((end_s - start_s - offset_s) * frame_rate + 1e-9)) + 1
    if n_frames < 1:
        raise InvalidTrajectories(f"the recording ({end_s - start_s:.4f} s) ends before the first video frame's "
                                  f"mid-exposure time ({offset_s:.4f} s)", duration_s=end_s - start_s)
    times_s = start_s + mid_exposure_times(n_frames, 1.0 / frame_rate, trigger_delay_s, exposure_s)
    truth = resample(selected, times_s, frame_rate=frame_rate)
    truth = Trajectories(truth.points, truth.names, truth.frame_rate, truth.time_s, {
        **truth.metadata, "resampled_to_video": {"frame_rate": float(frame_rate),
                                                 "trigger_delay_s": float(trigger_delay_s),
                                                 "exposure_s": float(exposure_s)}})
    if isinstance(rng, np.random.Generator):
        generator, seed_metadata = rng, {"rng_state": rng.bit_generator.state}
    else:
        generator, seed_metadata = np.random.default_rng(int(rng)), {"seed": int(rng)}
    rig_source = "given"
    if rig is None:
        rig, rig_source = fit_ring_rig(truth.points), "fitted ring"
    true_px = np.stack([camera.project(truth.points.reshape(-1, 3)).reshape(n_frames, len(markers), 2)
                        for camera in rig])
    size = np.array([camera.size_px for camera in rig], dtype=np.float64)
    visible = inside_image(rig, truth.points)
    occlusion = self_occlusion(truth.points, markers, rig.centers_world)
    corrupted = corrupt_with_events(true_px, visible, corruption, generator, pairs=left_right_pairs(markers),
                                    limbs=limb_groups(markers), occlusion=occlusion, frame_rate=frame_rate,
                                    image_size_px=size)
    metadata = {
        "simulated": True, "generator": "simulate_scene", "corruption": corruption.as_dict(), **seed_metadata,
        "rig": rig_source, "frame_rate": float(frame_rate), "trigger_delay_s": float(trigger_delay_s),
        "exposure_s": float(exposure_s),
        "ground_truth": {key: value for key, value in ground_truth.metadata.items()
                         if isinstance(value, str | int | float | bool)},
    }
    detections = Detections(corrupted.keypoints, rig.names, tuple(markers), frame_rate, metadata)
    return Scene(rig=rig, detections=detections, ground_truth=truth, true_px=true_px, visible=visible,
                 occlusion=occlusion, events=corrupted.events)
