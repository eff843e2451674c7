"""Learning a lab's correction of a base augmenter from its marker-based recordings (``residual``).

Each training recording gives wild keypoints synthesised from its markers (``core.synthetic.wild_keypoints``)
and, with ``noisy_draws`` more copies carrying the detector's and triangulation's errors
(``augmentations.corrupt_keypoints``), the base augmenter is run on every copy once. The correction c_m of
every marker m (metres, in its segment's frame) is then the minimiser of

    mean over recorded frames of ‖base_f + R_f c − marker_f‖  +  (prior_s / T) · mean_m ‖c_m‖² / bound

with T the training recordings' seconds (the zero correction weighs like ``prior_s`` seconds of agreement:
thin data moves little), each frame weighted by its duration (a 200 Hz recording counts as much per second as
a 100 Hz one), and c = bound · θ / √(1 + ‖θ‖²) so that no correction is longer than ``bound_mm``. θ starts at
zero — the untrained lab model is exactly the base — and full-batch Adam runs ``max_iterations`` steps. The
loss log records the training and held-out errors, with the base's own beside them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from anatomocap.core.augmentation.base import Augmenter
from anatomocap.core.augmenter_training.augmentations import corrupt_keypoints
from anatomocap.core.augmenter_training.config import AugmenterTrainingConfig
from anatomocap.core.augmenter_training.residual import ResidualCorrection, marker_rotations
from anatomocap.core.augmenter_training.segment_frames import MARKER_SEGMENTS
from anatomocap.core.errors import InvalidDataset
from anatomocap.core.trajectories import Trajectories


@dataclass(frozen=True, eq=False)
class TrainingRecording:
    """One marker-based recording made ready for training.

    Attributes:
        name: where it came from (a file name), for messages and the loss log.
        keypoints: (F, K, 3) metres, Z up: the wild keypoints synthesised from its markers.
        markers: (F, M, 3) metres, Z up: the lab's markers, NaN where absent.
        time_s: (F,) sample times.
        height_m, mass_kg: the subject's.
    """

    name: str
    keypoints: np.ndarray
    markers: np.ndarray
    time_s: np.ndarray
    height_m: float
    mass_kg: float

    @property
    def frame_period_s(self) -> float:
        return float(np.median(np.diff(self.time_s))) if len(self.time_s) > 1 else 1.0

    def split(self, fraction: float) -> tuple[TrainingRecording, TrainingRecording]:
        """(the first 1 − fraction of the frames, the last ``fraction``): two contiguous blocks of time."""
        cut = int(round(len(self.time_s) * (1 - fraction)))
        first = replace(self, name=f"{self.name}[:{cut}]", keypoints=self.keypoints[:cut],
                        markers=self.markers[:cut], time_s=self.time_s[:cut])
        last = replace(self, name=f"{self.name}[{cut}:]", keypoints=self.keypoints[cut:],
                       markers=self.markers[cut:], time_s=self.time_s[cut:])
        return first, last


@dataclass(eq=False)
class TrainedResidual:
    """A learnt correction and how it was learnt.

    Attributes:
        correction: the offsets (on top of the base named in it).
        keypoint_names: (K,) the recordings' keypoints. lab_marker_names: (L,) the lab's markers; those the
            base gives and a segment carries are corrected (``correction.marker_names``), the others are not
            given (``training["not_given"]``).
        config: the training parameters.
        log: one record per ``eval_every`` steps: ``iteration``, ``train_error_mm``, ``holdout_error_mm``
            (None without held-out recordings), ``elapsed_s``.
        train_error_mm, holdout_error_mm: of the final correction; ``base_train_error_mm``,
            ``base_holdout_error_mm``: the base's own on the same frames.
        training: ``recordings``, ``holdout`` (names), ``frames``, ``seconds`` (of recording), ``not_given``,
            ``elapsed_s``.
    """

    correction: ResidualCorrection
    keypoint_names: tuple[str, ...]
    lab_marker_names: tuple[str, ...]
    config: AugmenterTrainingConfig
    log: list[dict] = field(default_factory=list)
    train_error_mm: float = float("nan")
    holdout_error_mm: float | None = None
    base_train_error_mm: float = float("nan")
    base_holdout_error_mm: float | None = None
    training: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class _Samples:
    """Every (frame, marker) of a set of recordings, ready for the loss: ``local`` (N, M, 3) metres, the
    recorded marker minus the base's in the marker's segment frame, Rᵀ (marker − base) (R is a rotation, so
    ‖base + R c − marker‖ = ‖c − local‖); ``weights`` (N, M) seconds, 0 where the marker, the base or the
    frame is missing."""

    local: np.ndarray
    weights: np.ndarray

    def error_mm(self, offsets_m: np.ndarray) -> float:
        """The duration-weighted mean distance (mm) of the corrected markers to the recorded ones."""
        distance = np.linalg.norm(self.local - offsets_m, axis=-1)
        return float(np.sum(distance * self.weights) / self.weights.sum() * 1000)


def _samples(recordings: Sequence[TrainingRecording], keypoint_names: Sequence[str], lab_markers: Sequence[str],
             names: Sequence[str], base: Augmenter, config: AugmenterTrainingConfig, draws: int,
             rng: np.random.Generator) -> _Samples:
    index = [list(lab_markers).index(n) for n in names]
    parts = []
    for recording in recordings:
        period = recording.frame_period_s
        for draw in range(draws + 1):
            points = recording.keypoints if draw == 0 else corrupt_keypoints(
                recording.keypoints, keypoint_names, config.augmentation, 1.0 / period, rng)
            keypoints = Trajectories(points, tuple(keypoint_names), 1.0 / period, recording.time_s)
            result = base.augment(keypoints, recording.height_m, recording.mass_kg)
            base_m = result.markers.select(names).points
            rotations = marker_rotations(points, keypoint_names, names)
            targets = recording.markers[:, index]
            local = np.einsum("fmji,fmj->fmi", rotations, targets - base_m)
            usable = np.isfinite(local).all(axis=-1)
            parts.append((np.nan_to_num(local), usable * period / (draws + 1)))
    return _Samples(*(np.concatenate([p[k] for p in parts]) for k in range(2)))


def train_residual(recordings: Sequence[TrainingRecording], keypoint_names: Sequence[str],
                   lab_marker_names: Sequence[str], base: Augmenter, config: AugmenterTrainingConfig, *,
                   holdout: Sequence[TrainingRecording] = (),
                   progress: Callable[[dict], None] | None = None) -> TrainedResidual:
    """Learn the lab's correction of ``base`` (module docstring).

    Args:
        recordings: training recordings (keypoints in ``keypoint_names`` order, markers in
            ``lab_marker_names`` order); static trials belong here too.
        base: the augmenter to correct (OpenCap's).
        holdout: recordings only measured, never trained on (the log's held-out error).
        progress: called with each log record.

    Raises:
        InvalidDataset: no recording; fewer than ``config.min_frames`` frames; no lab marker the base gives and
            a segment carries (the lab's markers named).
    """
    if not recordings:
        raise InvalidDataset("no training recording given")
    frames = sum(len(r.time_s) for r in recordings)
    if frames < config.min_frames:
        raise InvalidDataset(f"too little training data: {frames} frames in {len(recordings)} recording(s); at "
                             f"least {config.min_frames} frames of recordings with the markers are needed",
                             frames=frames, needed_frames=config.min_frames)
    started = time.perf_counter()
    names = tuple(n for n in lab_marker_names if n in MARKER_SEGMENTS and n in base.marker_names)
    if not names:
        raise InvalidDataset(f"none of the lab's markers {list(lab_marker_names)} is one {base.name} gives",
                             markers=list(lab_marker_names))
    rng = np.random.default_rng(config.seed)
    train = _samples(recordings, keypoint_names, lab_marker_names, names, base, config, config.noisy_draws, rng)
    held = (_samples(holdout, keypoint_names, lab_marker_names, names, base, config, 0, rng) if holdout else None)
    seconds = float(sum(r.frame_period_s * len(r.time_s) for r in recordings))
    bound_m = config.bound_mm / 1000
    pull = config.prior_s / seconds

    torch.set_num_threads(config.threads)
    local_t, weights_t = torch.from_numpy(train.local), torch.from_numpy(train.weights)
    theta = torch.zeros((len(names), 3), dtype=torch.float64, requires_grad=True)
    optimizer = torch.optim.Adam([theta], lr=config.learning_rate)

    def offsets(value: torch.Tensor) -> torch.Tensor:
        return bound_m * value / torch.sqrt(1 + (value**2).sum(dim=-1, keepdim=True))

    trained = TrainedResidual(ResidualCorrection.zero(names, base), tuple(keypoint_names), tuple(lab_marker_names),
                              config, base_train_error_mm=train.error_mm(np.zeros((len(names), 3))),
                              base_holdout_error_mm=held.error_mm(np.zeros((len(names), 3))) if held else None)
    for iteration in range(1, config.max_iterations + 1):
        c = offsets(theta)
        distance = torch.sqrt(((local_t - c) ** 2).sum(dim=-1) + 1e-12)
        loss = (distance * weights_t).sum() / weights_t.sum() + pull * (c**2).sum(dim=-1).mean() / bound_m
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if iteration % config.eval_every == 0 or iteration == config.max_iterations:
            current = offsets(theta).detach().numpy()
            record = {"iteration": iteration, "train_error_mm": train.error_mm(current),
                      "holdout_error_mm": held.error_mm(current) if held else None,
                      "elapsed_s": time.perf_counter() - started}
            trained.log.append(record)
            if progress is not None:
                progress(record)
    final = offsets(theta).detach().numpy()
    trained.correction = ResidualCorrection(names, final, base.name, base.sha256)
    trained.train_error_mm = train.error_mm(final)
    trained.holdout_error_mm = held.error_mm(final) if held else None
    trained.training = {"recordings": [r.name for r in recordings], "holdout": [r.name for r in holdout],
                        "frames": frames, "seconds": seconds,
                        "not_given": [n for n in lab_marker_names if n not in names],
                        "elapsed_s": time.perf_counter() - started}
    return trained
