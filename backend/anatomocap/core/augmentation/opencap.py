"""OpenCap's LSTM marker augmenter v0.3, run with onnxruntime on the CPU.

Model: Uhlrich et al., "OpenCap: Human movement dynamics from smartphone videos", PLoS Comput. Biol. 19(10),
2023; the ONNX conversion shipped in the pose2sim wheel (``Pose2Sim/MarkerAugmenter/LSTM/v0.3_{lower,upper}``;
augmenter code marked Apache-2.0, Copyright 2022 OpenCap; package BSD-3-Clause). Two networks: lower body
(15 keypoints → 35 markers) and upper body (7 → 8), ``names``.

Preprocessing exactly as ``Pose2Sim/markerAugmentation.py`` (augment_markers_all) feeds the network:

1. the keypoints in metres in a Y-up frame (OpenSim's; Pose2Sim's TRCs are Y up). Our world is Z up, so
   (x, y, z)_world → (y, z, x), the TRC Y-up axes (``io/trc.py``), and back for the outputs. The features
   are relative to the mid-hip, so the horizontal heading does not matter beyond what the network learnt;
2. subtract the mid-hip from every feature keypoint, divide by the height (m);
3. append height (m) and mass (kg) as two constant features (47 lower, 23 upper);
4. (x − mean) / std with the model's ``mean.npy``/``std.npy``;
5. one sequence [1, T, F] (``inputs``), float32; the output ``output_0`` [1, T, 3M] × height + mid-hip.

Rate: OpenCap records and processes video at 60 Hz (its app's default ``framerate`` 60; the training data of
the marker augmenter were resampled to 60 Hz, Falisse et al. 2024 for the successor). A trial at another
rate is resampled to ``trained_rate_hz`` per segment (linear interpolation) and the outputs back to the
trial's frame times; ``trained_rate_hz=None`` feeds the trial's own rate (to measure how much it matters).
Gaps and segments: ``segments.SegmentPolicy``; never NaN in the network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import onnxruntime

from anatomocap.core.augmentation.base import AugmentedMarkers, marker_sources
from anatomocap.core.augmentation.inputs import augmenter_inputs
from anatomocap.core.augmentation.names import (
    APPROXIMATE_RRIS40,
    LOWER_FEATURES,
    LOWER_RESPONSES,
    UPPER_FEATURES,
    UPPER_RESPONSES,
    output_name,
)
from anatomocap.core.augmentation.segments import SegmentPolicy, fill_short_gaps, segments
from anatomocap.core.errors import InvalidAugmenterModel, InvalidSubject, InvalidTrajectories
from anatomocap.core.trajectories import Trajectories

#: World (Z up) → model frame (Y up): model (X, Y, Z) = world (Y, Z, X), as io/trc.py's Y-up TRC.
_TO_MODEL = (1, 2, 0)
_TO_WORLD = (2, 0, 1)

#: Plausible subject measurements (the model's training set: 1.70 ± 0.07 m, 66 ± 8 kg; wider bounds here
#: only refuse values that are surely errors: units or swapped fields).
HEIGHT_RANGE_M = (0.8, 2.5)
MASS_RANGE_KG = (15.0, 300.0)


@dataclass(frozen=True, eq=False)
class ModelPart:
    """One network of the augmenter with its normalisation.

    Attributes:
        name: e.g. ``"v0.3_lower"``.
        onnx: the ONNX file's bytes.
        mean, std: (F_in,) feature normalisation (3 × keypoints + height + mass).
        features: OpenCap input keypoint names; responses: output marker names, in model order.
    """

    name: str
    onnx: bytes
    mean: np.ndarray
    std: np.ndarray
    features: tuple[str, ...]
    responses: tuple[str, ...]

    def __post_init__(self) -> None:
        n_features = 3 * len(self.features) + 2
        if np.shape(self.mean) != (n_features,) or np.shape(self.std) != (n_features,):
            raise InvalidAugmenterModel(f"{self.name}: mean/std must have {n_features} values, got "
                                        f"{np.shape(self.mean)} and {np.shape(self.std)}", part=self.name)
        if not (np.all(np.isfinite(self.std)) and np.all(np.asarray(self.std) > 0)):
            raise InvalidAugmenterModel(f"{self.name}: std must be positive and finite", part=self.name)


def lower_part(onnx: bytes, mean: np.ndarray, std: np.ndarray) -> ModelPart:
    return ModelPart("v0.3_lower", onnx, np.asarray(mean, np.float64), np.asarray(std, np.float64),
                     LOWER_FEATURES, LOWER_RESPONSES)


def upper_part(onnx: bytes, mean: np.ndarray, std: np.ndarray) -> ModelPart:
    return ModelPart("v0.3_upper", onnx, np.asarray(mean, np.float64), np.asarray(std, np.float64),
                     UPPER_FEATURES, UPPER_RESPONSES)


def check_subject(height_m: float | None, mass_kg: float | None) -> tuple[float, float]:
    """The subject's height and mass as floats, or one clear error naming what is missing or implausible."""
    missing = [name for name, value in (("height_m", height_m), ("mass_kg", mass_kg)) if value is None]
    if missing:
        # Its inputs are scaled by height and take height and mass as features.
        raise InvalidSubject.missing_measurements(missing, "The anatomical markers", missing=missing)
    height, mass = float(height_m), float(mass_kg)
    if not (np.isfinite(height) and HEIGHT_RANGE_M[0] <= height <= HEIGHT_RANGE_M[1]):
        raise InvalidSubject.out_of_range("height_m", height, *HEIGHT_RANGE_M, "The anatomical markers")
    if not (np.isfinite(mass) and MASS_RANGE_KG[0] <= mass <= MASS_RANGE_KG[1]):
        raise InvalidSubject.out_of_range("mass_kg", mass, *MASS_RANGE_KG, "The anatomical markers")
    return height, mass


def _resample(values: np.ndarray, time_s: np.ndarray, new_time_s: np.ndarray) -> np.ndarray:
    """Linear interpolation of (T, D) finite samples to other times (held at the ends)."""
    return np.stack([np.interp(new_time_s, time_s, column) for column in values.T], axis=1)


class OpenCapAugmenter:
    """OpenCap's LSTM augmenter v0.3 (module docstring); implements ``base.Augmenter``.

    Args:
        lower, upper: the two networks (``io.augmenter_model.load_opencap_lstm`` reads them from the wheel).
        sha256: checksum identifying the model files together (hex).
        policy: gap and segment policy.
        trained_rate_hz: rate the model was trained at (60); None: run at the trial's rate.
        threads: onnxruntime intra-op threads (1: one CPU core, the figure ALGORITHMS.md §8 quotes).
    """

    name = "opencap-lstm-v0.3"

    def __init__(self, lower: ModelPart, upper: ModelPart, sha256: str, *, policy: SegmentPolicy | None = None,
                 trained_rate_hz: float | None = 60.0, threads: int = 1) -> None:
        self.parts = (lower, upper)
        self.sha256 = sha256
        self.policy = SegmentPolicy() if policy is None else policy
        self.trained_rate_hz = trained_rate_hz
        self.marker_names = tuple(output_name(name) for part in self.parts for name in part.responses)
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        try:
            self._sessions = [onnxruntime.InferenceSession(part.onnx, options, providers=["CPUExecutionProvider"])
                              for part in self.parts]
        except Exception as exc:  # onnxruntime raises its own untyped errors for a bad model file
            raise InvalidAugmenterModel(f"the augmenter's ONNX model cannot be loaded: {exc}") from exc

    def _run(self, session, part: ModelPart, features: np.ndarray, mid_hip: np.ndarray, height: float,
             mass: float) -> np.ndarray:
        """(T, 3K) model-frame keypoints → (T, 3M) model-frame markers, one sequence."""
        relative = (features - np.tile(mid_hip, len(part.features))) / height
        inputs = np.concatenate([relative, np.full((len(relative), 1), height), np.full((len(relative), 1), mass)],
                                axis=1)
        inputs = (inputs - part.mean) / part.std
        outputs = session.run(["output_0"], {"inputs": inputs[None].astype(np.float32)})[0][0]
        return outputs.astype(np.float64) * height + np.tile(mid_hip, len(part.responses))

    def augment(self, keypoints: Trajectories, height_m: float, mass_kg: float) -> AugmentedMarkers:
        """See ``base.Augmenter.augment``; ``details`` gives per-part segments, derived inputs and the rates."""
        height, mass = check_subject(height_m, mass_kg)
        already = sorted(set(keypoints.names) & set(self.marker_names))
        if already:
            raise InvalidTrajectories(f"the input already holds augmented or anatomical markers ({already[:6]}): "
                                      "augment the detector's wild keypoints, not a marker file", markers=already)
        features_needed = tuple(dict.fromkeys(LOWER_FEATURES + UPPER_FEATURES))
        up_world = np.eye(3)[2]
        inputs = augmenter_inputs(keypoints, features_needed, up_world)
        time_s = keypoints.time_s
        n_frames = keypoints.n_frames
        names, blocks, details = [], [], {"parts": {}, "derived_inputs": inputs.derived,
                                          "input_sources": inputs.sources, "policy": self.policy.to_dict(),
                                          "trained_rate_hz": self.trained_rate_hz,
                                          "trial_rate_hz": keypoints.frame_rate}
        any_segment = False
        for part, session in zip(self.parts, self._sessions, strict=True):
            stacked = np.concatenate([inputs.points[f][:, list(_TO_MODEL)] for f in (*part.features, "MidHip")],
                                     axis=1)
            filled = fill_short_gaps(stacked, time_s, self.policy.max_gap_s)
            runs = segments(np.isfinite(filled).all(axis=1), time_s, self.policy.min_segment_s)
            out = np.full((n_frames, 3 * len(part.responses)), np.nan)
            for run in runs:
                t = time_s[run]
                block = filled[run]
                resample = (self.trained_rate_hz is not None
                            and abs(keypoints.frame_rate - self.trained_rate_hz) > 1e-3 * self.trained_rate_hz)
                if resample:
                    model_t = t[0] + np.arange(int(np.ceil((t[-1] - t[0]) * self.trained_rate_hz)) + 1) \
                        / self.trained_rate_hz
                    block = _resample(block, t, model_t)
                result = self._run(session, part, block[:, :-3], block[:, -3:], height, mass)
                out[run] = _resample(result, model_t, t) if resample else result
            any_segment = any_segment or bool(runs)
            details["parts"][part.name] = {"segments": [[r.start, r.stop] for r in runs],
                                           "frames_augmented": int(sum(r.stop - r.start for r in runs))}
            names += [output_name(name) for name in part.responses]
            blocks.append(out.reshape(n_frames, len(part.responses), 3)[:, :, list(_TO_WORLD)])
        if not any_segment:
            raise InvalidTrajectories(
                f"no frame has all the keypoints the augmenter needs (after filling gaps up to "
                f"{self.policy.max_gap_s:g} s): the trial is all gaps for it", frames=n_frames)
        detected = list(keypoints.names)
        sources = {**{name: "detected" for name in detected}, **{name: "augmented" for name in names}}
        approximate = tuple(sorted(APPROXIMATE_RRIS40 & set(names)))
        metadata = {**keypoints.metadata,
                    "marker_sources": marker_sources(self.name, self.sha256, sources, approximate)}
        markers = Trajectories(np.concatenate([keypoints.points, *blocks], axis=1), tuple(detected + names),
                               keypoints.frame_rate, keypoints.time_s, metadata)
        return AugmentedMarkers(markers=markers, sources=sources, model=self.name, sha256=self.sha256,
                                approximate=approximate, details=details)
