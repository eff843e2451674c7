"""Parameters of a lab augmenter and of its training, with named presets.

``default`` is what ``anatomocap augmenter train`` uses: a 2-layer bidirectional GRU of 64 units (about
0.13 M weights) trained on 1.28 s windows at 50 Hz, small enough to train in minutes on two CPU cores.
``tiny`` is for tests: a few iterations of a very small network.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from anatomocap.core.config import CheckedConfig, choice, integer, number
from anatomocap.core.errors import InvalidConfig

ARCHITECTURES = ("bigru", "tcn")


@dataclass(frozen=True)
class AugmentationConfig(CheckedConfig, what="augmentation"):
    """Random changes applied to every training window (inputs and targets together where geometric).

    Attributes:
        yaw: rotate the whole window about the vertical by a uniform angle in [−π, π).
        scale_range: uniform scale of all positions (and the height; the mass by its square, BMI kept).
        mirror_probability: reflect the window in a vertical plane and swap every left/right label pair of
            keypoints and markers (RRIS40 and COCO-WholeBody mirrors, ``markerset.mirror``).
        noise_m: per-axis white noise of a triangulated keypoint (m).
        bias_m, bias_time_s: per-axis slowly varying offset of each keypoint (an AR(1) process with this
            correlation time): the detector's correlated error (``CorruptionModel.bias_time_s`` = 0.3 s).
        dropout_rate_hz, dropout_duration_s: gaps in a keypoint's trajectory (Markov bursts), filled by linear
            interpolation as at inference.
        swap_rate_hz, swap_duration_s: bursts where a left/right keypoint pair trade places (the commonest gross
            error of 2D detectors, MARKERSET.md), surviving triangulation.
        outlier_probability, outlier_m: single-frame gross errors of a keypoint and their per-axis spread (m).
    """

    yaw: bool = True
    scale_range: tuple[float, float] = (0.9, 1.1)
    mirror_probability: float = number(0.5, at_least=0, at_most=1)
    noise_m: float = number(0.006, at_least=0)
    bias_m: float = number(0.010, at_least=0)
    bias_time_s: float = number(0.3, above=0)
    dropout_rate_hz: float = number(0.1, at_least=0)
    dropout_duration_s: float = number(0.2, above=0)
    swap_rate_hz: float = number(0.05, at_least=0)
    swap_duration_s: float = number(0.1, above=0)
    outlier_probability: float = number(0.003, at_least=0, at_most=1)
    outlier_m: float = number(0.05, at_least=0)

    def check(self) -> None:
        low, high = self.scale_range
        if not 0 < low <= high:
            raise InvalidConfig(f"scale_range must be 0 < low ≤ high, got {self.scale_range}", field="scale_range")


#: No augmentation at all (evaluation on clean keypoints, tests).
NO_AUGMENTATION = AugmentationConfig(yaw=False, scale_range=(1.0, 1.0), mirror_probability=0.0, noise_m=0.0,
                                     bias_m=0.0, dropout_rate_hz=0.0, swap_rate_hz=0.0, outlier_probability=0.0)


@dataclass(frozen=True)
class NetworkConfig(CheckedConfig, what="augmenter network"):
    """Attributes:
        architecture: ``"bigru"`` (bidirectional GRU) or ``"tcn"`` (non-causal dilated temporal convolution).
        hidden: units per direction (GRU) or channels (TCN).
        layers: GRU layers or TCN blocks (dilations 1, 2, 4, …).
        kernel: TCN kernel size (odd).
        dropout: between layers, in training.
    """

    architecture: str = choice("bigru", ARCHITECTURES)
    hidden: int = integer(64, at_least=1)
    layers: int = integer(2, at_least=1)
    kernel: int = integer(5, at_least=1)
    dropout: float = number(0.1, at_least=0, below=1)

    def check(self) -> None:
        if self.kernel % 2 == 0:
            raise InvalidConfig(f"augmenter network: kernel must be odd, got {self.kernel}", field="kernel")


@dataclass(frozen=True)
class AugmenterTrainingConfig(CheckedConfig, what="augmenter training", key="training"):
    """Attributes:
        rate_hz: every recording is resampled to this rate; the model runs at it (inputs are resampled to it
            and its outputs back to the input's times).
        window_frames: training windows (at ``rate_hz``).
        batch_size: windows per step.
        max_iterations: the run ends here at the latest.
        eval_every: iterations between held-out evaluations (early stopping, loss log).
        patience: stop after this many evaluations without a better held-out error; the best weights are kept.
        learning_rate, weight_decay: AdamW.
        min_frames: the training recordings must give at least this many frames at ``rate_hz`` together.
        holdout_fraction: with a single training recording, the held-out set is its last contiguous block of
            this share (a block of time, never scattered frames); with several, whole recordings are held out.
        seed: weights, windows and augmentations.
        threads: torch CPU threads.
    """

    network: NetworkConfig = field(default_factory=NetworkConfig)
    augmentation: AugmentationConfig = field(default_factory=AugmentationConfig)
    rate_hz: float = number(50.0, above=0)
    window_frames: int = integer(64, at_least=8)
    batch_size: int = integer(16, at_least=1)
    max_iterations: int = integer(1000, at_least=1)
    eval_every: int = integer(100, at_least=1)
    patience: int = integer(6, at_least=1)
    learning_rate: float = number(2e-3, above=0)
    weight_decay: float = number(1e-4, at_least=0)
    min_frames: int = integer(128, at_least=1)
    holdout_fraction: float = number(0.25, above=0, below=1)
    seed: int = 0
    threads: int = integer(1, at_least=1)

    def check(self) -> None:
        if self.min_frames < self.window_frames:
            raise InvalidConfig("min_frames must be at least window_frames", field="min_frames")


PRESETS: dict[str, AugmenterTrainingConfig] = {
    "default": AugmenterTrainingConfig(),
    "tcn": AugmenterTrainingConfig(network=NetworkConfig(architecture="tcn", hidden=96, layers=4)),
    "tiny": AugmenterTrainingConfig(network=NetworkConfig(hidden=16, layers=1, dropout=0.0), window_frames=32,
                                    batch_size=4, max_iterations=30, eval_every=10, patience=2, min_frames=64),
}


def preset(name: str, **overrides: Any) -> AugmenterTrainingConfig:
    """A named preset with some fields replaced.

    Raises:
        InvalidConfig: an unknown preset.
    """
    if name not in PRESETS:
        raise InvalidConfig(f"unknown augmenter preset {name!r}; known: {sorted(PRESETS)}", field="preset")
    return replace(PRESETS[name], **overrides)
