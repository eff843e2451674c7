"""Parameters of a lab augmenter's training, with named presets.

A lab augmenter is OpenCap's augmenter plus the lab's own placement: a correction of each marker, a fixed
vector in its segment's frame (``residual``). ``default`` is what ``anatomocap augmenter train`` uses; ``tiny``
is for tests (a few iterations, one noisy draw).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from anatomocap.core.augmenter_training.segment_frames import FRAME_DEFINITIONS
from anatomocap.core.config import CheckedConfig, choice, integer, number
from anatomocap.core.errors import InvalidConfig


@dataclass(frozen=True)
class AugmentationConfig(CheckedConfig, what="augmentation"):
    """The detector's and triangulation's errors drawn on the training keypoints (``augmentations``).

    Attributes:
        noise_m: per-axis white noise of a triangulated keypoint (m).
        bias_m, bias_time_s: per-axis slowly varying offset of each keypoint (an AR(1) process with this
            correlation time): the detector's correlated error (``CorruptionModel.bias_time_s`` = 0.3 s).
        dropout_rate_hz, dropout_duration_s: gaps in a keypoint's trajectory (Markov bursts); none in training
            (OpenCap fills its own gaps; a dropped keypoint would leave a segment frame undefined).
        swap_rate_hz, swap_duration_s: bursts where a left/right keypoint pair trade places (the commonest gross
            error of 2D detectors, MARKERSET.md), surviving triangulation.
        outlier_probability, outlier_m: single-frame gross errors of a keypoint and their per-axis spread (m).
        smoothed: the corrupted keypoints then go through the temporal model's output smoother (its
            ``robust-smoother`` preset: ``core.triangulation.temporal``), as the service's default triangulation
            (``temporal``) hands its keypoints to the augmenter; False: as ``strategic`` hands them, unsmoothed.
    """

    noise_m: float = number(0.006, at_least=0)
    bias_m: float = number(0.010, at_least=0)
    bias_time_s: float = number(0.3, above=0)
    dropout_rate_hz: float = number(0.0, at_least=0)
    dropout_duration_s: float = number(0.2, above=0)
    swap_rate_hz: float = number(0.05, at_least=0)
    swap_duration_s: float = number(0.1, above=0)
    outlier_probability: float = number(0.003, at_least=0, at_most=1)
    outlier_m: float = number(0.05, at_least=0)
    smoothed: bool = choice(True, (True, False))


#: No keypoint errors at all (evaluation on clean keypoints, tests).
NO_AUGMENTATION = AugmentationConfig(noise_m=0.0, bias_m=0.0, dropout_rate_hz=0.0, swap_rate_hz=0.0,
                                     outlier_probability=0.0, smoothed=False)


@dataclass(frozen=True)
class AugmenterTrainingConfig(CheckedConfig, what="augmenter training", key="training"):
    """How the lab's correction of OpenCap's markers is learnt (``train.train_residual``).

    Attributes:
        augmentation: the keypoint errors of the noisy copies of each training recording.
        segment_frames: the frames the corrections live in (``segment_frames.FRAME_DEFINITIONS``; stored with
            the model, and a checkpoint without it was trained in ``"trunk-x"``). ``"elbow-plane"`` lowered
            every same-lab held-out scene of the lab-augmenter benchmark by 0.1–0.3 mm and the other-lab
            scenes by 0.25 mm on the mean (markers worse than OpenCap 135 → 121 over them; ``docs/benchmarks.md``).
        noisy_draws: noisy copies of each recording trained on beside the clean one (OpenCap is run on each).
        bound_mm: no correction is longer than this: a lab places a landmark centimetres from where OpenCap's
            training lab did; a larger disagreement in one recording is mostly OpenCap failing in that
            recording's poses (≈ 90 mm at the elbows in biobuddy's hip movements), which does not transfer to
            other motions. 20 mm was CHOSEN ON the lab-augmenter benchmark's own scenes (its ``--bounds``
            comparison, ``docs/benchmarks.md``: 40 mm made some held-out scenes worse than OpenCap; 15–30 mm
            kept all better; 20 mm is the middle), so those figures are not an independent test of the bound.
        prior_s: the zero correction counts as this many seconds of recording agreeing with OpenCap (the
            pull toward zero weighs ``prior_s`` / the training recordings' seconds): thin data moves little.
        gate_blocks: the gate (``train``, issue 29): each training recording is cut into this many blocks of
            time, the correction learnt on all blocks but one and measured on that one, in turn; a marker keeps
            its correction only where it lowers that marker's error on every block. 0 (or 1, the default): no
            gate, every marker corrected — the gate (4 blocks, 0.5 mm) changed the benchmark's counts of markers
            worse than OpenCap by 0 or 1 per scene and its means by −0.1 to +0.6 mm (``docs/benchmarks.md``),
            so it is an option, not the default.
        gate_margin_mm: by more than this (mm) on every block.
        max_iterations: full-batch Adam steps. learning_rate: Adam's.
        eval_every: steps between records of the training and held-out errors (the loss log).
        min_frames: the training recordings must have at least this many frames together.
        seed: the noisy draws.
        threads: torch CPU threads.
    """

    augmentation: AugmentationConfig = field(default_factory=AugmentationConfig)
    segment_frames: str = choice("elbow-plane", FRAME_DEFINITIONS)
    noisy_draws: int = integer(2, at_least=0)
    bound_mm: float = number(20.0, above=0)
    prior_s: float = number(0.25, at_least=0)
    gate_blocks: int = integer(0, at_least=0, at_most=20)
    gate_margin_mm: float = number(0.5, at_least=0)
    max_iterations: int = integer(300, at_least=1)
    learning_rate: float = number(0.05, above=0)
    eval_every: int = integer(50, at_least=1)
    min_frames: int = integer(20, at_least=1)
    seed: int = 0
    threads: int = integer(1, at_least=1)

    def check(self) -> None:
        if self.augmentation.dropout_rate_hz > 0:
            raise InvalidConfig("augmenter training: the noisy draws take no dropouts (OpenCap fills its own "
                                "gaps; a dropped keypoint would leave a segment frame undefined)",
                                field="augmentation.dropout_rate_hz")


PRESETS: dict[str, AugmenterTrainingConfig] = {
    "default": AugmenterTrainingConfig(),
    "tiny": AugmenterTrainingConfig(noisy_draws=1, max_iterations=40, eval_every=10),
}


def preset(name: str, **overrides: Any) -> AugmenterTrainingConfig:
    """A named preset with some fields replaced.

    Raises:
        InvalidConfig: an unknown preset.
    """
    if name not in PRESETS:
        raise InvalidConfig(f"unknown augmenter preset {name!r}; known: {sorted(PRESETS)}", field="preset")
    return replace(PRESETS[name], **overrides)
