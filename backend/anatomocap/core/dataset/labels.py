"""2D labels from marker-based trajectories: mid-exposure timing, projection, visibility, wild joint centres.

Paper §III-B.1: "the 3D marker trajectories with a sampling rate of 200 Hz are linearly interpolated from the
two nearest samples at the middle timing of the video camera exposure and projected to each video camera".
Video frame k is exposed around ``t_k = time_offset + k·T + delay + exposure/2`` on the mocap clock
(:func:`anatomocap.core.timing.mid_exposure_times`), plus each camera's exposure offset when the calibration
fitted one (``VideoTiming.camera_offsets_s``: each camera's labels are projected at its own time); a frame
whose neighbouring mocap samples are missing has no label for that marker
(:func:`anatomocap.core.timing.resample`, no gap filling).

The 67 keypoints (:data:`KEYPOINTS67`) are the 40 RRIS40 markers followed by the 27 wild keypoints. Paper
§III-C: "12 keypoints containing the joint centers ... are augmented in the annotation if possible": the wild
joint centres come from the markers through :func:`anatomocap.core.joint_centres.joint_centres` (NaN where a
formula's inputs are missing); the other 15 wild keypoints (face, feet, fingers) are never labelled here.

Visibility follows COCO: 2 labelled and visible, 1 labelled but hidden behind the body, 0 unlabelled (missing,
behind the camera, or outside the image). Self-occlusion is optional and approximate. The body is modelled as
capsules (pelvis, lower and upper trunk, neck, head, thighs, shanks, feet, upper arms, forearms) between
marker midpoints and joint centres. An anatomical marker is hidden when the ray from the camera centre passes
within a capsule's radius of its axis before reaching the marker; for the marker's own segment (a marker lies
on the surface, often closer to the axis than the radius) the radius is cut to the marker's own distance from
the axis less ``margin_m``, so a marker is hidden by its own segment exactly when it faces away. Joint
centres lie inside the body and keep visibility 2 wherever they are in the image (COCO's convention for
joints).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from anatomocap.core.camera import Camera, Rig
from anatomocap.core.config import CheckedConfig, integer, number
from anatomocap.core.errors import InvalidConfig, InvalidDataset
from anatomocap.core.joint_centres import WILD_JOINT_CENTRE_KEYPOINTS, joint_centres
from anatomocap.core.markerset import KEYPOINTS67, RRIS40_HAND_LABELS, RRIS40_LABELS
from anatomocap.core.timing import mid_exposure_times, resample
from anatomocap.core.trajectories import Trajectories

#: The markers a dataset needs by default: RRIS40 without the hand markers (which RRIS's own recordings lack).
DEFAULT_REQUIRED_MARKERS: tuple[str, ...] = tuple(m for m in RRIS40_LABELS if m not in RRIS40_HAND_LABELS)

#: COCO visibility flags.
UNLABELLED, HIDDEN, VISIBLE = 0, 1, 2


@dataclass(frozen=True)
class VideoTiming:
    """When the video frames were exposed, on the mocap's clock.

    Attributes:
        frame_period_s: T, the trigger period (1 / video frame rate), seconds.
        trigger_delay_s: trigger pulse to exposure start, seconds.
        exposure_s: exposure time, seconds (the paper's people recordings: 3.888 ms).
        time_offset_s: mocap time of the first trigger pulse, seconds (0 when both start together).
        camera_offsets_s: {camera: exposure offset, seconds} against the nominal mid-exposure time, as a
            mocap-assisted calibration fits them (its file's ``time_offsets_s``); a camera not named has none.
    """

    frame_period_s: float
    trigger_delay_s: float = 0.0
    exposure_s: float = 0.0
    time_offset_s: float = 0.0
    camera_offsets_s: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        offsets = {str(k): float(v) for k, v in dict(self.camera_offsets_s).items()}
        if not np.isfinite(self.time_offset_s) or not all(np.isfinite(list(offsets.values()))):
            raise InvalidConfig("time_offset_s and camera_offsets_s must be finite", field="time_offset_s")
        object.__setattr__(self, "camera_offsets_s", offsets)
        mid_exposure_times(1, self.frame_period_s, self.trigger_delay_s, self.exposure_s)

    def times_s(self, n_frames: int, camera: str | None = None) -> np.ndarray:
        """(F,) mid-exposure time of video frames 0…F−1 on the mocap clock, seconds; of ``camera`` (its
        exposure offset added) when named."""
        offset_s = self.camera_offsets_s.get(camera, 0.0) if camera is not None else 0.0
        return mid_exposure_times(n_frames, self.frame_period_s, self.trigger_delay_s,
                                  self.exposure_s) + float(self.time_offset_s) + offset_s

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class OcclusionConfig(CheckedConfig, what="occlusion model"):
    """The capsule body model of the optional self-occlusion test (radii in metres, see the module docstring).

    Attributes:
        pelvis_m, trunk_m, neck_m, head_m, thigh_m, shank_m, foot_m, upper_arm_m, forearm_m: capsule radii.
        margin_m: a marker is hidden by its own segment only when the ray passes this much closer to the axis.
        samples: points tested along the last ``reach_m`` of each ray (ending ``margin_m`` before the marker).
    """

    pelvis_m: float = number(0.09, above=0)
    trunk_m: float = number(0.11, above=0)
    neck_m: float = number(0.05, above=0)
    head_m: float = number(0.09, above=0)
    thigh_m: float = number(0.07, above=0)
    shank_m: float = number(0.05, above=0)
    foot_m: float = number(0.04, above=0)
    upper_arm_m: float = number(0.045, above=0)
    forearm_m: float = number(0.035, above=0)
    margin_m: float = number(0.01, above=0)
    samples: int = integer(60, at_least=1)
    reach_m: float = number(1.2, above=0)


@dataclass(frozen=True)
class LabelConfig(CheckedConfig, what="labels"):
    """How labels are made.

    Attributes:
        required_markers: RRIS40 labels the recording must contain (at least one finite sample each).
        occlusion: mark keypoints hidden by the body (visibility 1) with :class:`OcclusionConfig`.
        occlusion_model: the capsule model.
        image_margin_px: a keypoint closer than this to the image border counts as outside.
    """

    required_markers: tuple[str, ...] = DEFAULT_REQUIRED_MARKERS
    occlusion: bool = False
    occlusion_model: OcclusionConfig = OcclusionConfig()
    image_margin_px: float = number(0.0, at_least=0)

    def check(self) -> None:
        unknown = [m for m in self.required_markers if m not in RRIS40_LABELS]
        if unknown:
            raise InvalidConfig(f"required markers are not RRIS40 labels: {unknown}", field="required_markers")


def check_required_markers(markers: Trajectories, required: tuple[str, ...]) -> None:
    """Raise ``InvalidDataset`` naming every required marker the recording lacks or never saw."""
    absent = [m for m in required if m not in markers.names]
    empty = [m for m in required if m in markers.names and not np.isfinite(markers.marker(m)).any()]
    if absent or empty:
        raise InvalidDataset(
            f"the mocap lacks {len(absent) + len(empty)} marker(s) the dataset needs: "
            f"{(absent + empty)[:20]}" + (f" ({len(empty)} present but never seen)" if empty else ""),
            missing_markers=absent, empty_markers=empty)


def keypoints67_world(markers: Trajectories) -> Trajectories:
    """The 67 keypoints in 3D: RRIS40 markers as recorded, the 12 wild joint centres from them.

    Args:
        markers: (F, M, 3) metres with RRIS40 labels (other names are ignored).

    Returns:
        (F, 67, 3) metres in :data:`KEYPOINTS67` order, same timing; NaN where unknown (absent markers, joint
        centres whose inputs are missing, the 15 wild keypoints without a formula).
    """
    anatomical = markers.select(RRIS40_LABELS, allow_missing=True)
    centres = joint_centres(anatomical)
    points = np.full((markers.n_frames, len(KEYPOINTS67), 3), np.nan)
    points[:, : len(RRIS40_LABELS)] = anatomical.points
    for centre, wild in WILD_JOINT_CENTRE_KEYPOINTS.items():
        points[:, KEYPOINTS67.index(wild)] = centres.marker(centre)
    return markers.with_points(points, KEYPOINTS67)


def project_keypoints(points_world: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Project 3D points through one camera (with its distortion).

    Args:
        points_world: (F, K, 3) metres, NaN where missing.

    Returns:
        ``(keypoints_px (F, K, 2), depth_m (F, K))``: distorted pixels and the camera-frame z; NaN where the
        point is missing or behind the camera.
    """
    points = np.asarray(points_world, dtype=np.float64)
    flat = points.reshape(-1, 3)
    keypoints_px = camera.project(flat).reshape(points.shape[:-1] + (2,))
    depth_m = (flat @ camera.cam_from_world_rotation[2] + camera.translation[2]).reshape(points.shape[:-1])
    depth_m = np.where(np.isfinite(keypoints_px).all(axis=-1), depth_m, np.nan)
    return keypoints_px, depth_m


def body_capsules(points67: np.ndarray, model: OcclusionConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The capsule body model (module docstring).

    Args:
        points67: (F, 67, 3) metres in :data:`KEYPOINTS67` order.
        model: the radii.

    Returns:
        ``(starts (F, G, 3), ends (F, G, 3), radii (G,))``; a capsule with a missing end is NaN.
    """
    def p(name: str) -> np.ndarray:
        return points67[:, KEYPOINTS67.index(name)]

    def mid(*names: str) -> np.ndarray:
        return np.mean([p(n) for n in names], axis=0)

    head = mid("RTEMP", "RHEAD", "LHEAD", "LTEMP")
    pelvis = mid("RASIS", "LASIS", "RPSIS", "LPSIS")
    chest_low, chest_high = mid("XPRO", "T10"), mid("STER", "C7")
    segments = [(mid("LASIS", "LPSIS"), mid("RASIS", "RPSIS"), model.pelvis_m),
                (pelvis, chest_low, model.trunk_m), (chest_low, chest_high, model.trunk_m),
                (chest_high, head, model.neck_m), (head, head, model.head_m)]
    for side, s in (("left", "L"), ("right", "R")):
        segments += [(p(f"{side}_hip"), p(f"{side}_knee"), model.thigh_m),
                     (p(f"{side}_knee"), p(f"{side}_ankle"), model.shank_m),
                     (p(f"{s}FCC"), mid(f"{s}FMT1", f"{s}FMT5"), model.foot_m),
                     (p(f"{side}_shoulder"), p(f"{side}_elbow"), model.upper_arm_m),
                     (p(f"{side}_elbow"), p(f"{side}_wrist"), model.forearm_m)]
    starts = np.stack([a for a, _, _ in segments], axis=1)
    ends = np.stack([b for _, b, _ in segments], axis=1)
    return starts, ends, np.array([r for _, _, r in segments])


def _axis_distance(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Distance of points (..., 3) to segments (..., G, 3) → (..., G); broadcasting over leading axes."""
    ab = ends - starts
    rel = points[..., None, :] - starts
    length2 = np.sum(ab * ab, axis=-1)
    t = np.clip(np.sum(rel * ab, axis=-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * ab, axis=-1)


def self_occlusion(points67_world: np.ndarray, center_world: np.ndarray,
                   model: OcclusionConfig = OcclusionConfig()) -> np.ndarray:
    """Which anatomical markers the body hides from a camera (capsule model, module docstring).

    Args:
        points67_world: (F, 67, 3) metres in :data:`KEYPOINTS67` order.
        center_world: (3,) camera centre, metres.
        model: capsule radii and ray sampling.

    Returns:
        (F, 67) bool, True where hidden; capsules with a missing end are ignored; missing keypoints and the
        wild joint centres are never hidden.
    """
    points = np.asarray(points67_world, dtype=np.float64)
    markers = points[:, : len(RRIS40_LABELS)]
    starts, ends, radii = body_capsules(points, model)
    hidden = np.zeros(points.shape[:2], dtype=bool)
    center = np.asarray(center_world, dtype=np.float64).reshape(1, 1, 3)
    fractions = np.linspace(0.0, 1.0, model.samples)
    for first in range(0, points.shape[0], 16):
        chunk = slice(first, first + 16)
        to_point = markers[chunk] - center                                   # (f, M, 3)
        distance = np.linalg.norm(to_point, axis=-1)                         # (f, M)
        direction = to_point / np.where(distance > 0, distance, 1.0)[..., None]
        near = np.maximum(distance - model.reach_m, 0.0)
        along = near[..., None] + (distance - near)[..., None] * fractions   # (f, M, S)
        samples = center[..., None, :] + direction[..., None, :] * along[..., None]
        a, b = starts[chunk][:, None], ends[chunk][:, None]                  # (f, 1, G, 3)
        own = _axis_distance(markers[chunk], a[:, 0], b[:, 0]) - model.margin_m  # (f, M, G)
        limit = np.clip(np.fmin(radii, own), 0.0, None)
        gap = _axis_distance(samples, a[:, :, None], b[:, :, None])         # (f, M, S, G)
        with np.errstate(invalid="ignore"):
            inside = gap < limit[:, :, None, :]
        hidden[chunk, : len(RRIS40_LABELS)] = inside.any(axis=(2, 3)) & np.isfinite(distance)
    return hidden


def visibility(keypoints_px: np.ndarray, size_px: tuple[int, int], *, hidden: np.ndarray | None = None,
               margin_px: float = 0.0) -> np.ndarray:
    """COCO visibility of projected keypoints.

    Args:
        keypoints_px: (F, K, 2) pixels, NaN where missing or behind the camera.
        size_px: image (width, height).
        hidden: (F, K) bool from :func:`self_occlusion`, or None for no occlusion test.
        margin_px: border inside which a keypoint counts as outside.

    Returns:
        (F, K) int8: 2 visible, 1 hidden by the body, 0 unlabelled (missing or outside the image).
    """
    width, height = size_px
    x, y = keypoints_px[..., 0], keypoints_px[..., 1]
    with np.errstate(invalid="ignore"):
        inside = ((x >= -0.5 + margin_px) & (x <= width - 0.5 - margin_px)
                  & (y >= -0.5 + margin_px) & (y <= height - 0.5 - margin_px))
    flags = np.where(inside, VISIBLE, UNLABELLED).astype(np.int8)
    if hidden is not None:
        flags[inside & hidden] = HIDDEN
    return flags


@dataclass(frozen=True, eq=False)
class ViewLabels:
    """The 67-keypoint labels of one camera's video.

    Attributes:
        camera: camera name.
        keypoints_px: (F, 67, 2) pixels (OpenCV convention), NaN where unlabelled.
        depth_m: (F, 67) camera-frame depth, metres, NaN where unknown.
        visibility: (F, 67) int8 COCO flags (2 visible, 1 hidden, 0 unlabelled).
    """

    camera: str
    keypoints_px: np.ndarray
    depth_m: np.ndarray
    visibility: np.ndarray


@dataclass(frozen=True, eq=False)
class SessionLabels:
    """Labels of every camera for F video frames.

    Attributes:
        points_world: (F, 67, 3) metres at the frames' mid-exposure times.
        times_s: (F,) mid-exposure times on the mocap clock.
        views: one :class:`ViewLabels` per camera, in the rig's order.
    """

    points_world: Trajectories
    times_s: np.ndarray
    views: tuple[ViewLabels, ...]

    def view(self, camera: str) -> ViewLabels:
        return next(v for v in self.views if v.camera == camera)


def label_session(markers: Trajectories, rig: Rig, timing: VideoTiming, n_frames: int,
                  config: LabelConfig = LabelConfig()) -> SessionLabels:
    """Labels of F video frames of every camera from one marker-based recording.

    Args:
        markers: the recording with RRIS40 labels, metres, in the calibration's world frame, on its own clock.
        rig: the video cameras, calibrated in the mocap's frame.
        timing: the video's exposure timing on the mocap clock.
        n_frames: F, the video's frame count (the same for every camera).
        config: required markers, occlusion, border.

    Raises:
        InvalidDataset: a required marker is missing from the recording; no video frame lies within it.
    """
    check_required_markers(markers, config.required_markers)
    times_s = timing.times_s(n_frames)
    points = keypoints67_world(resample(markers, times_s, frame_rate=1.0 / timing.frame_period_s))
    if not np.isfinite(points.points).any():
        raise InvalidDataset(f"none of the {n_frames} video frames (mid-exposure {times_s[0]:.3f}–"
                             f"{times_s[-1] if n_frames else 0:.3f} s) lies within the mocap's "
                             f"{markers.time_s[0]:.3f}–{markers.time_s[-1]:.3f} s",
                             frames=int(n_frames))
    views = []
    for camera in rig:
        at_camera = points.points
        if timing.camera_offsets_s.get(camera.name, 0.0) != 0.0:
            at_camera = keypoints67_world(resample(markers, timing.times_s(n_frames, camera.name),
                                                   frame_rate=1.0 / timing.frame_period_s)).points
        keypoints_px, depth_m = project_keypoints(at_camera, camera)
        hidden = (self_occlusion(at_camera, camera.center_world, config.occlusion_model)
                  if config.occlusion else None)
        flags = visibility(keypoints_px, camera.size_px, hidden=hidden, margin_px=config.image_margin_px)
        keypoints_px = np.where((flags > 0)[..., None], keypoints_px, np.nan)
        views.append(ViewLabels(camera.name, keypoints_px, np.where(flags > 0, depth_m, np.nan), flags))
    return SessionLabels(points, times_s, tuple(views))
