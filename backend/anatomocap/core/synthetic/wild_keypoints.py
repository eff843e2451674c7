"""Wild keypoints synthesised from marker-based recordings: what a video detector would report.

A video pose detector (MediaPipe, OpenPose, the wild part of the 67-keypoint model) places joint keypoints at
the joints and a few points on the head, hands and feet. From a recording with RRIS40 labels
(``io.ground_truth.read_ground_truth``) this module computes those keypoints in 3D, under our COCO-WholeBody
names (``markerset.WILD27``, the names ``core/detection/mediapipe_pose.py`` emits), so that benchmark scenes
can feed the keypoint-to-marker augmenter with motion whose anatomical markers are known.

Rules (u(v) = v / ‖v‖, mid(a, b) = (a + b) / 2), per side s ∈ {R, L} (side names ``right``/``left``):

- Joint keypoints are our joint centres (``core/joint_centres.py``): ``{side}_hip`` = Bell & Brand ``sHJC``,
  ``{side}_knee`` = mid(sFLE, sFME), ``{side}_ankle`` = mid(sFAL, sTAM), ``{side}_shoulder`` = the Rab
  shoulder ``sSJC``, ``{side}_elbow`` = mid(sHLE, sHME), ``{side}_wrist`` = mid(sRSP, sUSP). When the
  recording lacks XPRO or T10 (the biobuddy files have no xiphoid marker), the shoulder uses the trunk axis
  u(mid(STER, C7) − pelvis centre) instead of the thorax axis, the pelvis centre being the mean of the four
  ASIS/PSIS markers (``metadata["wild_keypoints"]["shoulder_axis"]`` says which).
- Feet: ``{side}_heel`` = sFCC (the posterior calcaneus marker is where a detector puts the heel);
  ``{side}_big_toe`` = sFMT1 + ``big_toe_extension`` × (sFMT1 − sFCC) and ``{side}_small_toe`` = sFMT5 +
  ``small_toe_extension`` × (sFMT5 − sFCC): the toe tips lie beyond the metatarsal heads along the foot.
  Defaults 0.30 and 0.15: with a heel-to-MT1 distance of ≈ 18 cm the big-toe tip lands ≈ 5.5 cm beyond the
  MT1 head and the small-toe tip ≈ 2.5 cm beyond MT5, the usual lengths of the phalanges (a modelling
  choice, not a measured fact).
- Head, in a head frame X = u(RTEMP − LTEMP) (right), forward F = u(mid(RHEAD, LHEAD) − mid(RTEMP, LTEMP))
  made orthogonal to X, up U = X × F: ``{side}_eye`` = sHEAD − ``eye_below_brow_m`` U (the eye below the
  eyebrow marker), ``{side}_ear`` = sTEMP − ``ear_below_temple_m`` U − ``ear_behind_temple_m`` F, ``nose`` =
  mid(RHEAD, LHEAD) − ``nose_below_brow_m`` U + ``nose_ahead_of_brow_m`` F. Recordings without the eyebrow
  markers (biobuddy) give no eyes and nose. These are rough placements: the augmenter does not use the head.
- Hands: ``{side}_forefinger1`` = sHMC2 (the 2nd MCP marker); ``{side}_pinky_finger1`` has no RRIS40
  counterpart and is never synthesised.

A keypoint whose inputs the recording lacks is left out (not NaN-filled): the result names only what could
be computed and ``metadata["wild_keypoints"]["absent"]`` lists the others with their missing markers. In a
frame where an input marker is missing the keypoint is NaN. The synthesis takes a detector's joint keypoint to
sit at the anatomical joint centre; real detectors' hips sit higher and wider than Bell & Brand's, so this
is a best case for the joint keypoints.

``simulate_wild_scene`` turns the keypoints into simulated 2D detections with the project's one simulator
(``scene.simulate_scene``, the documented ``corruption.CorruptionModel``), keeping the anatomical markers as
ground truth at the same video times.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.errors import InvalidConfig, UnknownMarkers
from anatomocap.core.joint_centres import JointCentreConfig, joint_centres, shoulder_joint_centres
from anatomocap.core.markerset import RRIS40_LABELS, WILD27
from anatomocap.core.synthetic.corruption import CorruptionModel
from anatomocap.core.synthetic.scene import Scene, simulate_scene
from anatomocap.core.trajectories import Trajectories

_SIDES = (("R", "right"), ("L", "left"))

#: Wild keypoint → the RRIS40 markers it is computed from (module docstring).
WILD_KEYPOINT_INPUTS: dict[str, tuple[str, ...]] = {
    "nose": ("RHEAD", "LHEAD", "RTEMP", "LTEMP"),
    **{f"{side}_eye": (f"{s}HEAD", "RHEAD", "LHEAD", "RTEMP", "LTEMP") for s, side in _SIDES},
    **{f"{side}_ear": (f"{s}TEMP", "RHEAD", "LHEAD", "RTEMP", "LTEMP") for s, side in _SIDES},
    **{f"{side}_shoulder": ("RACR", "LACR", "STER", "C7") for _, side in _SIDES},
    **{f"{side}_elbow": (f"{s}HLE", f"{s}HME") for s, side in _SIDES},
    **{f"{side}_wrist": (f"{s}RSP", f"{s}USP") for s, side in _SIDES},
    **{f"{side}_hip": ("RASIS", "LASIS", "RPSIS", "LPSIS") for _, side in _SIDES},
    **{f"{side}_knee": (f"{s}FLE", f"{s}FME") for s, side in _SIDES},
    **{f"{side}_ankle": (f"{s}FAL", f"{s}TAM") for s, side in _SIDES},
    **{f"{side}_big_toe": (f"{s}FMT1", f"{s}FCC") for s, side in _SIDES},
    **{f"{side}_small_toe": (f"{s}FMT5", f"{s}FCC") for s, side in _SIDES},
    **{f"{side}_heel": (f"{s}FCC",) for s, side in _SIDES},
    **{f"{side}_forefinger1": (f"{s}HMC2",) for s, side in _SIDES},
}


@dataclass(frozen=True)
class WildKeypointConfig:
    """Placement parameters of the synthesis (module docstring); the defaults are the ``default`` preset.

    Attributes:
        big_toe_extension: big-toe tip beyond MT1, × heel-to-MT1 distance (0.30).
        small_toe_extension: small-toe tip beyond MT5, × heel-to-MT5 distance (0.15).
        eye_below_brow_m: eye centre below the eyebrow marker, metres (0.02).
        ear_below_temple_m, ear_behind_temple_m: ear below and behind the temple marker, metres (0.03, 0.04).
        nose_below_brow_m, nose_ahead_of_brow_m: nose tip below and ahead of mid-eyebrows, metres (0.05, 0.02).
        joint_centres: the joint-centre rules (C-Motion's Bell & Brand, Rab 0.17).

    Raises:
        InvalidConfig: a negative or non-finite parameter.
    """

    big_toe_extension: float = 0.30
    small_toe_extension: float = 0.15
    eye_below_brow_m: float = 0.02
    ear_below_temple_m: float = 0.03
    ear_behind_temple_m: float = 0.04
    nose_below_brow_m: float = 0.05
    nose_ahead_of_brow_m: float = 0.02
    joint_centres: JointCentreConfig = field(default_factory=JointCentreConfig.c_motion)

    def __post_init__(self) -> None:
        for name in ("big_toe_extension", "small_toe_extension", "eye_below_brow_m", "ear_below_temple_m",
                     "ear_behind_temple_m", "nose_below_brow_m", "nose_ahead_of_brow_m"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < 0:
                raise InvalidConfig(f"wild keypoint parameter {name} must be >= 0, got {value}",
                                    parameter=name, value=value)
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict:
        return asdict(self)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, v / norm, np.nan)


def _head_keypoints(p, config: WildKeypointConfig) -> dict[str, np.ndarray]:
    right = _unit(p("RTEMP") - p("LTEMP"))
    brow = 0.5 * (p("RHEAD") + p("LHEAD"))
    forward = brow - 0.5 * (p("RTEMP") + p("LTEMP"))
    forward = _unit(forward - np.sum(forward * right, axis=-1, keepdims=True) * right)
    up = np.cross(right, forward)
    out = {"nose": brow - config.nose_below_brow_m * up + config.nose_ahead_of_brow_m * forward}
    for s, side in _SIDES:
        out[f"{side}_eye"] = p(f"{s}HEAD") - config.eye_below_brow_m * up
        out[f"{side}_ear"] = p(f"{s}TEMP") - config.ear_below_temple_m * up - config.ear_behind_temple_m * forward
    return out


def wild_keypoints(markers: Trajectories, config: WildKeypointConfig | None = None) -> Trajectories:
    """3D wild keypoints (COCO-WholeBody names) from RRIS40-labelled markers, by the module's rules.

    Args:
        markers: (F, K, 3) metres with RRIS40 labels (e.g. ``read_ground_truth``); extras are ignored.
        config: placement parameters; ``None`` is :class:`WildKeypointConfig` ().

    Returns:
        Trajectories (F, W, 3), metres, same timing, the W computable keypoints in ``WILD27`` order; NaN in
        frames where an input is missing. ``metadata`` is the markers' plus ``"wild_keypoints"``: the config,
        ``absent`` ({keypoint: missing markers}), ``shoulder_axis`` (``"thorax"`` or ``"trunk"``) and a
        ``synthesised: True`` flag.

    Raises:
        UnknownMarkers: the markers allow none of the keypoints.
    """
    config = WildKeypointConfig() if config is None else config
    present = set(markers.names)
    needed = sorted({label for labels in WILD_KEYPOINT_INPUTS.values() for label in labels} | {"XPRO", "T10"})
    m = markers.select(needed, allow_missing=True)

    def p(label: str) -> np.ndarray:
        return m.marker(label)

    centres = joint_centres(m, config.joint_centres)
    thorax = {"XPRO", "T10"} <= present
    if thorax:
        rsjc, lsjc = centres.marker("RSJC"), centres.marker("LSJC")
    else:
        pelvis = np.mean([p(label) for label in ("RASIS", "LASIS", "RPSIS", "LPSIS")], axis=0)
        rsjc, lsjc = shoulder_joint_centres(p("RACR"), p("LACR"), p("STER"), p("C7"), pelvis, pelvis,
                                            config.joint_centres)
    values = {"right_shoulder": rsjc, "left_shoulder": lsjc, **_head_keypoints(p, config)}
    for s, side in _SIDES:
        values[f"{side}_hip"] = centres.marker(f"{s}HJC")
        values[f"{side}_knee"] = centres.marker(f"{s}KJC")
        values[f"{side}_ankle"] = centres.marker(f"{s}AJC")
        values[f"{side}_elbow"] = centres.marker(f"{s}EJC")
        values[f"{side}_wrist"] = centres.marker(f"{s}WJC")
        heel = p(f"{s}FCC")
        values[f"{side}_heel"] = heel
        values[f"{side}_big_toe"] = p(f"{s}FMT1") + config.big_toe_extension * (p(f"{s}FMT1") - heel)
        values[f"{side}_small_toe"] = p(f"{s}FMT5") + config.small_toe_extension * (p(f"{s}FMT5") - heel)
        values[f"{side}_forefinger1"] = p(f"{s}HMC2")
    absent = {name: [label for label in labels if label not in present]
              for name, labels in WILD_KEYPOINT_INPUTS.items() if not set(labels) <= present}
    names = [name for name in WILD27 if name in WILD_KEYPOINT_INPUTS and name not in absent]
    if not names:
        raise UnknownMarkers("the markers allow none of the wild keypoints (they need RRIS40 labels such as "
                             f"RASIS, RFLE, RFAL); they have {list(markers.names)[:12]}",
                             names=list(markers.names)[:40])
    points = np.stack([values[name] for name in names], axis=1)
    points[~np.isfinite(points).all(axis=2)] = np.nan
    metadata = dict(markers.metadata)
    metadata["wild_keypoints"] = {"synthesised": True, "config": config.to_dict(), "absent": absent,
                                  "shoulder_axis": "thorax" if thorax else "trunk"}
    return Trajectories(points, tuple(names), markers.frame_rate, markers.time_s, metadata)


@dataclass(frozen=True, eq=False)
class WildScene:
    """A simulated video trial seen by a wild-keypoint detector, with its anatomical truth.

    Attributes:
        scene: the simulated scene; ``scene.detections`` holds only the wild keypoints (what the video
            detector reports), ``scene.ground_truth`` the wild keypoints and the anatomical markers at the
            video frames' mid-exposure times (``true_px``, ``visible``, ``occlusion`` and ``events`` follow
            ``scene.ground_truth.names``).
        keypoints: the wild keypoint names of the detections.
        anatomical: the RRIS40 markers of ``scene.ground_truth`` (the truth the augmenter is measured
            against), metres, at the video times.
    """

    scene: Scene
    keypoints: tuple[str, ...]
    anatomical: Trajectories


def simulate_wild_scene(markers: Trajectories, rig: Rig | None, corruption: CorruptionModel,
                        rng: np.random.Generator | int, *, config: WildKeypointConfig | None = None,
                        keypoints: Sequence[str] | None = None, **timing) -> WildScene:
    """Simulated 2D detections of the wild keypoints of a marker-based recording.

    The wild keypoints (:func:`wild_keypoints`) and the RRIS40 markers are simulated together by
    ``scene.simulate_scene`` (mid-exposure resampling, projection, the documented corruption; the wild
    keypoints of a leg, an arm or the head's side invert with their limb, ``scene.LIMBS``), so that both
    share the video frames; the detections keep only the wild keypoints.

    Args:
        markers: RRIS40-labelled recording, metres, Z up.
        rig: the cameras, or None to fit an 8-camera ring to the motion.
        corruption: the detector error model.
        rng: generator or seed.
        config: keypoint placement; default :class:`WildKeypointConfig` ().
        keypoints: the wild keypoints the simulated detector reports (e.g. ``MEDIAPIPE_KEYPOINTS``: no small
            toes); default every keypoint :func:`wild_keypoints` computes. Ones it cannot compute are
            left out.
        **timing: ``frame_rate``, ``trigger_delay_s``, ``exposure_s`` of ``simulate_scene``.

    Returns:
        The :class:`WildScene`.

    Raises:
        UnknownMarkers: no wild keypoint or no RRIS40 marker can be made from the recording.
    """
    wild = wild_keypoints(markers, config)
    names = list(wild.names) if keypoints is None else [k for k in keypoints if k in wild.names]
    if not names:
        raise UnknownMarkers(f"none of the requested keypoints {list(keypoints or [])[:8]} can be synthesised "
                             f"from this recording (it allows {list(wild.names)})", requested=list(keypoints or []))
    anatomical = [label for label in RRIS40_LABELS if label in markers.names]
    combined = Trajectories(np.concatenate([markers.select(anatomical).points, wild.select(names).points], axis=1),
                            tuple(anatomical) + tuple(names), markers.frame_rate, markers.time_s, wild.metadata)
    scene = simulate_scene(combined, rig, corruption, rng, markers=list(combined.names), **timing)
    detections = scene.detections.select_keypoints(names)
    scene = Scene(rig=scene.rig, detections=detections, ground_truth=scene.ground_truth, true_px=scene.true_px,
                  visible=scene.visible, occlusion=scene.occlusion, events=scene.events)
    return WildScene(scene=scene, keypoints=tuple(names), anatomical=scene.ground_truth.select(anatomical))
