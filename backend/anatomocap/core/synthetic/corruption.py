"""How a 2D keypoint detector errs: the one seeded model the benchmark scenes use.

A heatmap keypoint detector (Keypoint R-CNN in the paper, §III-C) returns, for every keypoint of a detected
person, the heatmap peak and its value as confidence (§III-E). Its errors fall into a few kinds, each a part
of ``CorruptionModel``:

- clean detections: near the truth, with white pixel noise whose spread grows as confidence falls, plus a
  slowly varying per-camera × marker bias (the error of a network is correlated from one frame to the next,
  since consecutive images are alike);
- occlusion bursts: while a landmark is hidden the detector still answers, guessing wrong by tens of pixels
  with an offset that drifts smoothly, at low confidence; bursts start more often when the landmark faces away
  from the camera (the ``occlusion`` score) and last a geometric (memoryless) number of frames;
- left/right inversions (the "inversion" of Ronchi & Perona, ICCV 2017: a keypoint placed at the wrong body
  part of the same person; MARKERSET.md: the commonest gross error of 2D detectors), at normal confidence —
  the detector's confident mistakes. Mostly whole limbs: in a limb-inversion burst every marker of a leg, an
  arm or the head's side (``limbs``, e.g. ``scene.limb_groups``) takes its mirror's position and the mirror
  limb takes its; the burst hazard grows as the two limbs overlap in that camera's image (``limb_overlap``),
  so inversions come where the limbs cross or lie side by side — side views at mid-swing, front and back
  views — and, the pose being their cause, in neighbouring cameras at the same time. Rarer single-pair
  swaps (one left/right pair on its own, at a view-independent rate) stand for the isolated confusions of
  one heatmap channel;
- gross outliers: single frames anywhere near the person, with a random confidence;
- misses: no answer (NaN x/y, confidence 0), for one keypoint or, when the person is not found, for every
  keypoint of a camera's frame; a corrupted point outside the image is dropped the same way.

Burst processes are two-state Markov chains per camera × marker (or × pair, × limb), started in their
stationary state, with per-frame probabilities ``1 − exp(−rate·Δt)`` so that the parameters are in seconds and
keep their meaning at any frame rate.
"""

from __future__ import annotations

import dataclasses
import enum
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.config import CheckedConfig, number
from anatomocap.core.errors import InvalidConfig


class Event(enum.IntEnum):
    """What happened to one keypoint of one camera in one frame (``Corrupted.events``)."""

    CLEAN = 0  #: near the truth: pixel noise and bias only
    OCCLUDED = 1  #: inside an occlusion burst: a wrong, drifting guess at low confidence
    SWAPPED = 2  #: inside a single-pair left/right swap burst: at the mirror's position, normal confidence
    OUTLIER = 3  #: a single-frame gross outlier near the person, random confidence
    MISSED = 4  #: not detected (NaN, confidence 0)
    DROPPED = 5  #: the corrupted point fell outside the image and was dropped (NaN, confidence 0)
    NOT_VISIBLE = 6  #: the true point is missing, behind the camera or outside the image (NaN, confidence 0)
    LIMB_SWAPPED = 7  #: in a limb-inversion burst: at the mirror's position with its limb, normal confidence


@dataclass(frozen=True)
class CorruptionModel(CheckedConfig, what="corruption model"):
    """Parameters of the detector error model; the defaults are the ``default`` preset.

    The default is set for a Keypoint R-CNN-class detector on 1920×1200 images of a person a few metres
    from the camera (300–700 px tall at f = 1500 px), as in the paper's lab (§III-A): errors of a few pixels, a
    confidence that is usually 0.7–0.95, and a few per cent of gross errors. On the built-in procedural walk
    seen by a fitted 8-camera ring (``simulate_scene``, 20 seeds) it gives a median error of about 3.4 px, a
    95th percentile of about 16 px, about 4.5 % of the detections more than 20 px off and about 1.5 % more
    than 50 px off (see the tests). Of the visible keypoints about 92.4 % are clean, 4.5 % wrong guesses of
    occlusion bursts, 1.2 % limb inversions, 0.2 % single-pair swaps, 0.5 % outliers and 1.2 % missed; the
    inversions make about 1.9 % of the leg and arm markers' detections (2.5 % of the legs', 1.3 % of the
    arms'; the head's 1.3 %). On the RRIS walking trial (``shared/data/mocap/rris-walking.tsv``) the figures
    are alike: a 95th percentile of about 19 px, 1.3 % limb inversions, 0.2 % single-pair swaps, and 2.2 % of
    the leg and arm markers' detections inverted (3.1 % of the legs', 0.6 % of the arms').

    Attributes:
        confidence_mean: mean confidence of a clean detection (Beta distributed), before occlusion.
        confidence_std: its standard deviation; 0 gives the mean exactly. Default 0.84 ± 0.10: heatmap peaks
            of well-seen landmarks.
        occlusion_confidence_loss: a clean detection's confidence is multiplied by ``1 − loss·score`` (score
            the self-occlusion in [0, 1]); 0.4: a landmark on the far side still scores > 0.5.
        noise_px: per-axis standard deviation of the white pixel noise at confidence 1; 1.2 px: the
            frame-to-frame jitter of a well-seen landmark (a heatmap cell covers several image pixels; the
            peak is refined to about one).
        noise_confidence_gain: the noise standard deviation is ``noise_px·(1 + gain·(1 − c))``; 4: at
            confidence 0.5 the spread is three times that of a certain detection.
        bias_px: per-axis standard deviation of the slowly varying bias (an AR(1) process per camera ×
            marker); 1.5 px: the landmark's systematic offset in a given pose and view.
        bias_time_s: correlation time of the bias; 0.3 s, about a third of a gait cycle.
        occlusion_rate_hz: occlusion bursts started per second for a landmark facing the camera (score 0);
            0.05 /s: a rare wrong guess, e.g. under a swinging arm.
        occlusion_rate_hidden_hz: bursts per second for a landmark facing straight away (score 1), linear
            in the score in between; 0.7 /s: a landmark facing straight away is guessed wrong about one
            frame in eight (stationary share 0.7 / (0.7 + 1 / 0.2 s)).
        occlusion_duration_s: mean length of a burst; 0.2 s (10 frames at 50 fps), a part of a gait phase.
        occlusion_offset_px: per-axis standard deviation of the wrong guess's offset at the start of a burst
            (its length is Rayleigh distributed, mean 1.25 × this); 18 px ≈ 5–7 cm on the subject.
        occlusion_drift_px_s: per-axis standard deviation of the offset's drift velocity (constant within a
            burst); 60 px/s: the guess slides a few pixels per frame.
        occlusion_confidence_min, occlusion_confidence_max: range of the (uniform) confidence during a
            burst; 0.05–0.35: the heatmap peak of a hidden landmark is weak.
        limb_swap_rate_hz: limb-inversion bursts started per second per camera × limb when the two sides'
            image centroids coincide; the hazard is this times ``limb_overlap``. 1.3 /s: where the limbs
            fully overlap about one frame in seven is inverted (stationary share r·τ / (1 + r·τ), τ the
            burst duration). Set so that inversions (both kinds) make about 2 % of the leg and arm markers'
            detections over a walking trial: Ronchi & Perona (ICCV 2017) find localization errors in about a
            quarter of the keypoints of state-of-the-art detectors on COCO, inversion among the main kinds; a
            single, well-lit, fully visible person filling a good part of a lab camera's image is much
            easier than COCO's crowds and small or truncated people, so a few per cent — 2 %, the middle of
            the 1.5–3 % such a lab allows.
        limb_swap_overlap: width s of the overlap function, in limb sizes: ``limb_overlap`` is
            ``exp(−½ (d_px / (s·r_px))²)`` with d_px (pixels) the distance between the two sides' image
            centroids and r_px (pixels) the limb's image size, the RMS distance of a side's markers from
            their centroid (mean of both sides), over the pairs visible on both sides. 0.5: the hazard is
            61 % of its peak when the centroids are half a limb size apart (the limbs cover each other: legs
            crossing at mid-swing in a side view), 14 % at one size (side by side: the legs in a front or back
            view) and 1 % at 1.5 sizes; a leg (knee to toes) 5–6 m from an f = 1500 px camera has r_px ≈ 55
            px, so its hazard halves at d_px ≈ 32 px.
        limb_swap_coupling: chance that a limb's start (or end) decision in a frame is one draw shared by
            all cameras rather than each camera's own; the per-camera statistics stay as above, but the
            cameras whose hazard is high at that moment are inverted together. 0.5: the pose causes the
            confusion, so cameras that see the limbs overlap alike (neighbours, opposite views) tend to err
            in the same frames, as real detectors do on near-identical images.
        pair_swap_rate_hz: single-pair swap bursts started per second per camera × left/right pair (any
            pair: also the acromia, ASIS and PSIS, which belong to no limb), whatever the view; 0.02 /s
            (about 0.25 % of a pair's detections): the isolated confusions of one heatmap channel, about a
            tenth of the inversions.
        swap_duration_s: mean length of a burst of either kind; 0.12 s (6 frames at 50 fps), about the time
            the legs take to pass each other at mid-swing.
        outlier_probability: chance that a detection is a gross outlier; 0.005.
        outlier_margin_px: outliers fall uniformly in the box around the person's visible true points grown
            by this on every side; 100 px.
        miss_probability: chance that a visible keypoint gets no answer; 0.01.
        frame_miss_probability: chance that the person is not found at all in a camera's frame; 0.002.

    Raises:
        InvalidConfig: a probability outside [0, 1], a negative spread or rate, a non-positive duration, a
            confidence mean or range outside [0, 1], or a Beta spread too large for its mean.
    """

    confidence_mean: float = number(0.84, at_least=0, at_most=1)
    confidence_std: float = number(0.10, at_least=0)
    occlusion_confidence_loss: float = number(0.4, at_least=0, at_most=1)
    noise_px: float = number(1.2, at_least=0)
    noise_confidence_gain: float = number(4.0, at_least=0)
    bias_px: float = number(1.5, at_least=0)
    bias_time_s: float = number(0.3, above=0)
    occlusion_rate_hz: float = number(0.05, at_least=0)
    occlusion_rate_hidden_hz: float = number(0.7, at_least=0)
    occlusion_duration_s: float = number(0.2, above=0)
    occlusion_offset_px: float = number(18.0, at_least=0)
    occlusion_drift_px_s: float = number(60.0, at_least=0)
    occlusion_confidence_min: float = number(0.05, at_least=0, at_most=1)
    occlusion_confidence_max: float = number(0.35, at_least=0, at_most=1)
    limb_swap_rate_hz: float = number(1.3, at_least=0)
    limb_swap_overlap: float = number(0.5, above=0)
    limb_swap_coupling: float = number(0.5, at_least=0, at_most=1)
    pair_swap_rate_hz: float = number(0.02, at_least=0)
    swap_duration_s: float = number(0.12, above=0)
    outlier_probability: float = number(0.005, at_least=0, at_most=1)
    outlier_margin_px: float = number(100.0, at_least=0)
    miss_probability: float = number(0.01, at_least=0, at_most=1)
    frame_miss_probability: float = number(0.002, at_least=0, at_most=1)

    def check(self) -> None:
        if self.occlusion_confidence_min > self.occlusion_confidence_max:
            raise InvalidConfig("corruption model: occlusion_confidence_min exceeds occlusion_confidence_max",
                                field="occlusion_confidence_min")
        mean, std = self.confidence_mean, self.confidence_std
        if std > 0 and not (0 < mean < 1 and std**2 < mean * (1 - mean)):
            raise InvalidConfig(f"corruption model: no Beta distribution has mean {mean} and std {std} "
                                f"(needs std² < mean·(1 − mean))", field="confidence_std", value=std)

    @classmethod
    def default(cls) -> CorruptionModel:
        """The calibrated default (see the class docstring)."""
        return cls()

    @classmethod
    def clean(cls) -> CorruptionModel:
        """A perfect detector: the exact projections, confidence 1, nothing missed."""
        return cls(confidence_mean=1.0, confidence_std=0.0, occlusion_confidence_loss=0.0, noise_px=0.0,
                   noise_confidence_gain=0.0, bias_px=0.0, occlusion_rate_hz=0.0, occlusion_rate_hidden_hz=0.0,
                   occlusion_offset_px=0.0, occlusion_drift_px_s=0.0, limb_swap_rate_hz=0.0,
                   pair_swap_rate_hz=0.0, outlier_probability=0.0, miss_probability=0.0,
                   frame_miss_probability=0.0)

    @classmethod
    def harsh(cls) -> CorruptionModel:
        """A poor detector (out-of-domain clothing or scene): about three times the default's error rates,
        twice its noise and larger wrong guesses."""
        return cls(confidence_mean=0.7, confidence_std=0.15, noise_px=2.4, bias_px=3.0,
                   occlusion_rate_hz=0.15, occlusion_rate_hidden_hz=3.0, occlusion_duration_s=0.3,
                   occlusion_offset_px=30.0, limb_swap_rate_hz=3.9, pair_swap_rate_hz=0.06,
                   swap_duration_s=0.2, outlier_probability=0.015, miss_probability=0.03, frame_miss_probability=0.01)

    @classmethod
    def preset(cls, name: str) -> CorruptionModel:
        """The preset ``default``, ``clean`` or ``harsh``.

        Raises:
            InvalidConfig: an unknown name.
        """
        presets = {"default": cls.default, "clean": cls.clean, "harsh": cls.harsh}
        if name not in presets:
            raise InvalidConfig(f"unknown corruption preset {name!r}; known: {sorted(presets)}",
                                field="preset", known=sorted(presets))
        return presets[name]()

    def as_dict(self) -> dict[str, float]:
        """The parameters as a JSON-ready dict (stored with every simulated scene)."""
        return {item.name: float(getattr(self, item.name)) for item in dataclasses.fields(self)}


@dataclass(frozen=True, eq=False)
class Corrupted:
    """Simulated detections and what happened to each keypoint.

    Attributes:
        keypoints: (C, F, K, 3) float32: x_px, y_px, confidence in [0, 1]; NaN x/y with confidence 0 where
            nothing was detected.
        events: (C, F, K) int8 ``Event`` codes.
    """

    keypoints: np.ndarray
    events: np.ndarray


def _switch_probability(rate_hz: np.ndarray | float, dt_s: float) -> np.ndarray:
    """Per-frame probability of at least one event of a Poisson process of this rate."""
    return -np.expm1(-np.asarray(rate_hz, dtype=np.float64) * dt_s)


def _markov_runs(start_p: np.ndarray, end_p: float, uniform: np.ndarray,
                 end_uniform: np.ndarray | None = None) -> np.ndarray:
    """Two-state chains along axis 1, started in the stationary state of frame 0.

    Args:
        start_p: (A, F, B) per-frame probability of switching on (may vary over frames).
        end_p: per-frame probability of switching off.
        uniform: (A, F, B) uniform draws in [0, 1) that decide the start of a run (and the first state).
        end_uniform: (A, F, B) uniform draws that decide its end; None uses ``uniform`` (each frame uses
            only one of the two, so one array suffices for independent chains).

    Returns:
        (A, F, B) bool, True while on.
    """
    end_uniform = uniform if end_uniform is None else end_uniform
    state = np.empty(uniform.shape, dtype=bool)
    denominator = start_p[:, 0] + end_p
    stationary = np.divide(start_p[:, 0], denominator, out=np.zeros_like(denominator), where=denominator > 0)
    state[:, 0] = uniform[:, 0] < stationary
    for f in range(1, uniform.shape[1]):
        was_on = state[:, f - 1]
        state[:, f] = np.where(was_on, end_uniform[:, f] >= end_p, uniform[:, f] < start_p[:, f])
    return state


def _coupled_uniforms(rng: np.random.Generator, shape: tuple[int, int, int], coupling: float) -> np.ndarray:
    """(C, F, G) uniform draws, each uniform on its own, whose (f, g) entry is one draw common to all C
    cameras with probability ``coupling`` and the camera's own draw otherwise."""
    own = rng.random(shape)
    common = rng.random(shape[1:])
    shared = rng.random(shape[1:]) < coupling
    return np.where(shared[None], common[None], own)


def _beta(rng: np.random.Generator, mean: float, std: float, shape: tuple[int, ...]) -> np.ndarray:
    if std == 0:
        return np.full(shape, mean)
    concentration = mean * (1 - mean) / std**2 - 1
    return rng.beta(mean * concentration, (1 - mean) * concentration, size=shape)


Limb = tuple[Sequence[int], Sequence[int]]


def _limb_indices(limbs: Sequence[Limb], n_keypoints: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Validated limbs as index arrays.

    Raises:
        InvalidConfig: sides of unequal length or empty, an index out of range, a keypoint used twice.
    """
    out = []
    for index, (side_a, side_b) in enumerate(limbs):
        a, b = np.asarray(side_a, dtype=np.int64).ravel(), np.asarray(side_b, dtype=np.int64).ravel()
        if a.size == 0 or a.size != b.size:
            raise InvalidConfig(f"limb {index}: its two sides need the same number (> 0) of keypoints, got "
                                f"{a.size} and {b.size}", field="limbs", limb=index)
        both = np.concatenate([a, b])
        if both.min() < 0 or both.max() >= n_keypoints or np.unique(both).size != both.size:
            raise InvalidConfig(f"limb {index}: keypoint indices out of range for {n_keypoints} keypoints "
                                f"or repeated", field="limbs", limb=index)
        out.append((a, b))
    return out


def limb_overlap(true_px: np.ndarray, visible: np.ndarray, limbs: Sequence[Limb], scale: float) -> np.ndarray:
    """How much the two sides of each limb overlap in each camera's image, in [0, 1].

    For a limb whose sides are the markers a_1…a_n and their mirrors b_1…b_n, over the pairs (a_i, b_i)
    whose two markers are visible in that camera and frame: d_px is the distance between the two sides'
    image centroids, r_px the limb's image size — the RMS distance of a side's markers from its centroid,
    averaged over the two sides — and the overlap is ``exp(−½ (d_px / (scale·r_px))²)``: 1 when the
    centroids coincide, e^(−1/2) ≈ 0.61 at ``d_px = scale·r_px``. Relative to the limb's own image size, it
    is the same for a near and a far subject. It drives the limb-inversion hazard (``CorruptionModel``).

    Args:
        true_px: (C, F, K, 2) true pixel positions.
        visible: (C, F, K) bool.
        limbs: G limbs, each two equally long keypoint index sequences, the i-th of one side the mirror of
            the i-th of the other.
        scale: the width, in limb sizes (> 0).

    Returns:
        (C, F, G) overlaps; 0 where fewer than two pairs of the limb are visible (no size to compare with)
        or where the visible markers coincide (r_px = 0).

    Raises:
        InvalidConfig: shapes that disagree, a bad limb (see ``corrupt_with_events``), a scale <= 0.
    """
    true_px = np.asarray(true_px, dtype=np.float64)
    visible = np.asarray(visible, dtype=bool)
    if true_px.ndim != 4 or true_px.shape[-1] != 2 or visible.shape != true_px.shape[:3]:
        raise InvalidConfig(f"true_px must be (C, F, K, 2) and visible (C, F, K); got {true_px.shape} and "
                            f"{visible.shape}", field="true_px")
    if not (np.isfinite(scale) and scale > 0):
        raise InvalidConfig(f"limb overlap scale must be positive, got {scale}", field="limb_swap_overlap",
                            value=float(scale))
    visible = visible & np.isfinite(true_px).all(axis=-1)
    limbs = _limb_indices(limbs, visible.shape[2])
    overlap = np.zeros(visible.shape[:2] + (len(limbs),))
    for g, (a, b) in enumerate(limbs):
        both = visible[:, :, a] & visible[:, :, b]
        count = np.maximum(both.sum(axis=-1), 1)
        centroids, spreads = [], []
        for side in (a, b):
            points = np.where(both[..., None], true_px[:, :, side], 0.0)
            centroid = points.sum(axis=2) / count[..., None]
            squared = np.where(both, ((points - centroid[:, :, None]) ** 2).sum(axis=-1), 0.0)
            centroids.append(centroid)
            spreads.append(np.sqrt(squared.sum(axis=-1) / count))
        size_px = 0.5 * (spreads[0] + spreads[1])
        usable = (both.sum(axis=-1) >= 2) & (size_px > 0)
        distance_px = np.linalg.norm(centroids[0] - centroids[1], axis=-1)
        ratio = distance_px / (scale * np.where(usable, size_px, 1.0))
        overlap[:, :, g] = np.where(usable, np.exp(-0.5 * ratio**2), 0.0)
    return overlap


def corrupt_with_events(true_px: np.ndarray, visible: np.ndarray, model: CorruptionModel,
                        rng: np.random.Generator, *, pairs: Sequence[tuple[int, int]] = (),
                        limbs: Sequence[Limb] = (), occlusion: np.ndarray | None = None,
                        frame_rate: float = 50.0,
                        image_size_px: np.ndarray | Sequence[int] | None = None) -> Corrupted:
    """Turn true projections into the detections of an imperfect detector (see the module docstring).

    Precedence where processes overlap: not visible > missed > outlier > occlusion burst > limb inversion >
    single-pair swap > clean. An inversion moves a marker only while its mirror is visible (a limb burst
    moves the limb's pairs that are visible on both sides and leaves the others clean); a burst that is
    masked by a higher kind keeps running underneath.

    Args:
        true_px: (C, F, K, 2) true pixel positions (NaN where unknown).
        visible: (C, F, K) bool, the true point is in front of the camera and inside its image.
        model: the error model.
        rng: the only source of randomness; equal generator states give equal output.
        pairs: (i, j) keypoint index pairs that are each other's left/right mirror
            (``markerset.left_right_pairs``), for single-pair swaps; none disables them.
        limbs: G limbs for limb inversions, each two equally long keypoint index sequences, the i-th of one
            side the mirror of the i-th of the other (``scene.limb_groups``); none disables them.
        occlusion: (C, F, K) self-occlusion score in [0, 1] (0: faces the camera, 1: faces straight away),
            clipped to [0, 1]; None means 0 everywhere.
        frame_rate: video frames per second (> 0), to turn the model's seconds into frames.
        image_size_px: (2,) or (C, 2) image (width, height); corrupted points outside [0, w − 1] ×
            [0, h − 1] are dropped. None keeps them.

    Returns:
        The keypoints and per-keypoint events.

    Raises:
        InvalidConfig: shapes that disagree, a pair or limb index out of range, a limb whose sides differ in
            length or that repeats a keypoint, a keypoint given two different mirrors by ``pairs`` and
            ``limbs``, a non-positive frame rate.
    """
    true_px = np.asarray(true_px, dtype=np.float64)
    visible = np.asarray(visible, dtype=bool)
    if true_px.ndim != 4 or true_px.shape[-1] != 2 or visible.shape != true_px.shape[:3]:
        raise InvalidConfig(f"true_px must be (C, F, K, 2) and visible (C, F, K); got {true_px.shape} and "
                            f"{visible.shape}", field="true_px")
    n_cameras, n_frames, n_keypoints = visible.shape
    if not frame_rate > 0:
        raise InvalidConfig(f"frame_rate must be positive, got {frame_rate}", field="frame_rate")
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= n_keypoints):
        raise InvalidConfig(f"left/right pair index out of range for {n_keypoints} keypoints", field="pairs")
    limb_index = _limb_indices(limbs, n_keypoints)
    mirror = np.full(n_keypoints, -1)
    for i, j in [*pairs.tolist(), *((i, j) for a, b in limb_index for i, j in zip(a, b, strict=True))]:
        for k, other in ((i, j), (j, i)):
            if mirror[k] not in (-1, other):
                raise InvalidConfig(f"keypoint {k} has two mirrors, {mirror[k]} and {other}", field="limbs",
                                    keypoint=int(k))
            mirror[k] = other
    if occlusion is None:
        score = np.zeros(visible.shape)
    else:
        score = np.asarray(occlusion, dtype=np.float64)
        if score.shape != visible.shape:
            raise InvalidConfig(f"occlusion must be {visible.shape}, got {score.shape}", field="occlusion")
        score = np.clip(np.nan_to_num(score, nan=0.0), 0.0, 1.0)
    visible = visible & np.isfinite(true_px).all(axis=-1)
    dt_s = 1.0 / frame_rate
    shape = visible.shape

    # Slowly varying bias: AR(1) with stationary std bias_px and correlation time bias_time_s.
    decay = np.exp(-dt_s / model.bias_time_s)
    innovations = rng.standard_normal((n_cameras, n_frames, n_keypoints, 2)) * model.bias_px
    bias = np.empty_like(innovations)
    bias[:, 0] = innovations[:, 0]
    for f in range(1, n_frames):
        bias[:, f] = decay * bias[:, f - 1] + np.sqrt(1 - decay**2) * innovations[:, f]

    # Clean detections: confidence and confidence-scaled white noise.
    confidence = _beta(rng, model.confidence_mean, model.confidence_std, shape)
    confidence = confidence * (1 - model.occlusion_confidence_loss * score)
    white = rng.standard_normal((n_cameras, n_frames, n_keypoints, 2))
    sigma = model.noise_px * (1 + model.noise_confidence_gain * (1 - confidence))
    position = true_px + bias + white * sigma[..., None]

    # Occlusion bursts: wrong guesses drifting from a random start offset, at low confidence.
    start_p = _switch_probability(model.occlusion_rate_hz
                                  + (model.occlusion_rate_hidden_hz - model.occlusion_rate_hz) * score, dt_s)
    occluded = _markov_runs(start_p, float(_switch_probability(1 / model.occlusion_duration_s, dt_s)),
                            rng.random(shape))
    started = occluded.copy()
    started[:, 1:] &= ~occluded[:, :-1]
    frame_index = np.broadcast_to(np.arange(n_frames)[None, :, None], shape)
    burst_start = np.maximum.accumulate(np.where(started, frame_index, 0), axis=1)
    offset0 = rng.standard_normal((n_cameras, n_frames, n_keypoints, 2)) * model.occlusion_offset_px
    drift = rng.standard_normal((n_cameras, n_frames, n_keypoints, 2)) * model.occlusion_drift_px_s
    camera_index = np.arange(n_cameras)[:, None, None]
    keypoint_index = np.arange(n_keypoints)[None, None, :]
    elapsed_s = ((frame_index - burst_start) * dt_s)[..., None]
    guess_offset = (offset0[camera_index, burst_start, keypoint_index]
                    + drift[camera_index, burst_start, keypoint_index] * elapsed_s)
    burst_confidence = rng.uniform(model.occlusion_confidence_min, model.occlusion_confidence_max, shape)
    burst_sigma = model.noise_px * (1 + model.noise_confidence_gain * (1 - burst_confidence))
    burst_position = true_px + bias + guess_offset + white * burst_sigma[..., None]

    # Left/right inversions at normal confidence: limb bursts per camera × limb with a hazard that grows with
    # the limbs' overlap in the image, and single-pair bursts per camera × pair at a constant rate.
    swap_end_p = float(_switch_probability(1 / model.swap_duration_s, dt_s))
    has_mirror = mirror >= 0
    mirror_px = np.full_like(true_px, np.nan)
    mirror_px[:, :, has_mirror] = true_px[:, :, mirror[has_mirror]]
    mirror_visible = np.zeros(shape, dtype=bool)
    mirror_visible[:, :, has_mirror] = visible[:, :, mirror[has_mirror]]
    limb_swapped = np.zeros(shape, dtype=bool)
    if limb_index:
        overlap = limb_overlap(true_px, visible, limb_index, model.limb_swap_overlap)
        limb_start_p = _switch_probability(model.limb_swap_rate_hz * overlap, dt_s)
        limb_runs = _markov_runs(limb_start_p, swap_end_p,
                                 _coupled_uniforms(rng, overlap.shape, model.limb_swap_coupling),
                                 _coupled_uniforms(rng, overlap.shape, model.limb_swap_coupling))
        for g, (a, b) in enumerate(limb_index):
            limb_swapped[:, :, a] |= limb_runs[:, :, g, None]
            limb_swapped[:, :, b] |= limb_runs[:, :, g, None]
    pair_swapped = np.zeros(shape, dtype=bool)
    if pairs.size:
        pair_shape = (n_cameras, n_frames, pairs.shape[0])
        pair_start_p = np.full(pair_shape, float(_switch_probability(model.pair_swap_rate_hz, dt_s)))
        pair_runs = _markov_runs(pair_start_p, swap_end_p, rng.random(pair_shape))
        pair_swapped[:, :, pairs[:, 0]] |= pair_runs
        pair_swapped[:, :, pairs[:, 1]] |= pair_runs
    limb_swapped &= visible & mirror_visible
    pair_swapped &= visible & mirror_visible
    swap_position = mirror_px + bias + white * sigma[..., None]

    # Gross outliers: uniform in the box around the person's visible true points, random confidence.
    outlier = rng.random(shape) < model.outlier_probability
    seen_px = np.where(visible[..., None], true_px, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with nothing visible: all-NaN boxes
        box_low = np.nanmin(seen_px, axis=2, keepdims=True) - model.outlier_margin_px
        box_high = np.nanmax(seen_px, axis=2, keepdims=True) + model.outlier_margin_px
    outlier_position = box_low + rng.random((n_cameras, n_frames, n_keypoints, 2)) * (box_high - box_low)
    outlier_confidence = rng.random(shape)

    missed = ((rng.random(shape) < model.miss_probability)
              | (rng.random((n_cameras, n_frames, 1)) < model.frame_miss_probability))

    events = np.full(shape, Event.CLEAN, dtype=np.int8)
    events[pair_swapped] = Event.SWAPPED
    events[limb_swapped] = Event.LIMB_SWAPPED
    events[occluded] = Event.OCCLUDED
    events[outlier] = Event.OUTLIER
    events[missed] = Event.MISSED
    events[~visible] = Event.NOT_VISIBLE

    keypoints = np.full((n_cameras, n_frames, n_keypoints, 3), np.nan)
    keypoints[..., 2] = 0.0
    for event, xy, conf in ((Event.CLEAN, position, confidence), (Event.SWAPPED, swap_position, confidence),
                            (Event.LIMB_SWAPPED, swap_position, confidence),
                            (Event.OCCLUDED, burst_position, burst_confidence),
                            (Event.OUTLIER, outlier_position, outlier_confidence)):
        where = events == event
        keypoints[where, :2] = xy[where]
        keypoints[where, 2] = conf[where]
    if image_size_px is not None:
        size = np.broadcast_to(np.asarray(image_size_px, dtype=np.float64).reshape(-1, 2), (n_cameras, 2))
        x, y = keypoints[..., 0], keypoints[..., 1]
        limit_x, limit_y = (size[:, 0] - 1)[:, None, None], (size[:, 1] - 1)[:, None, None]
        with np.errstate(invalid="ignore"):
            outside = np.isfinite(x) & ~((x >= 0) & (x <= limit_x) & (y >= 0) & (y <= limit_y))
        events[outside] = Event.DROPPED
        keypoints[outside] = (np.nan, np.nan, 0.0)
    keypoints[..., 2] = np.clip(keypoints[..., 2], 0.0, 1.0)
    return Corrupted(keypoints.astype(np.float32), events)


def corrupt(true_px: np.ndarray, visible: np.ndarray, model: CorruptionModel, rng: np.random.Generator, *,
            pairs: Sequence[tuple[int, int]] = (), limbs: Sequence[Limb] = (),
            occlusion: np.ndarray | None = None, frame_rate: float = 50.0,
            image_size_px: np.ndarray | Sequence[int] | None = None) -> np.ndarray:
    """Simulated detections (C, F, K, 3) float32 = x_px, y_px, confidence; see ``corrupt_with_events``."""
    return corrupt_with_events(true_px, visible, model, rng, pairs=pairs, limbs=limbs, occlusion=occlusion,
                               frame_rate=frame_rate, image_size_px=image_size_px).keypoints
