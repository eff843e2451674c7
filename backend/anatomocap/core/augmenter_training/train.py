"""Training a lab augmenter, and running it.

The training set is the lab's marker-based recordings, each with the wild keypoints synthesised from its
markers (``core.synthetic.wild_keypoints``) and the subject's height and mass. Every step draws
``batch_size`` windows of ``window_frames`` (a recording chosen in proportion to its length, a random start),
changes each at random (:mod:`.augmentations`), and minimises the mean Euclidean distance between predicted
and recorded markers (in heights; markers a recording lacks are left out of its loss). Every ``eval_every``
steps the held-out recordings (whole, with a fixed draw of the keypoint errors) are predicted; the run stops
after ``patience`` evaluations without improvement and keeps the best weights.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from anatomocap.core.augmenter_training.augmentations import Window, augment_window, corrupt_keypoints
from anatomocap.core.augmenter_training.config import AugmenterTrainingConfig
from anatomocap.core.augmenter_training.features import fill_gaps, input_features, resample, to_local, to_world
from anatomocap.core.augmenter_training.model import SequenceAugmenterNet
from anatomocap.core.errors import InvalidDataset, InvalidTrajectories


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

    def at_rate(self, rate_hz: float) -> Window:
        """The recording resampled to ``rate_hz`` (linear; NaN where a neighbour is missing)."""
        start, stop = float(self.time_s[0]), float(self.time_s[-1])
        times = start + np.arange(int(np.floor((stop - start) * rate_hz + 1e-9)) + 1) / rate_hz
        return Window(resample(self.keypoints, self.time_s, times), resample(self.markers, self.time_s, times),
                      self.height_m, self.mass_kg)

    def split(self, fraction: float) -> tuple[TrainingRecording, TrainingRecording]:
        """(the first 1 − fraction of the frames, the last ``fraction``): two contiguous blocks of time."""
        cut = int(round(len(self.time_s) * (1 - fraction)))
        first = replace(self, name=f"{self.name}[:{cut}]", keypoints=self.keypoints[:cut],
                        markers=self.markers[:cut], time_s=self.time_s[:cut])
        last = replace(self, name=f"{self.name}[{cut}:]", keypoints=self.keypoints[cut:],
                       markers=self.markers[cut:], time_s=self.time_s[cut:])
        return first, last


@dataclass(eq=False)
class TrainedAugmenter:
    """A trained network and what it was trained on.

    Attributes:
        net: in eval mode, the best weights by held-out error.
        keypoint_names: (K,) its inputs, in order. marker_names: (M,) its outputs.
        config: the training parameters.
        log: one record per evaluation: ``iteration``, ``train_loss_mm`` (mean of the steps since the last
            record), ``holdout_error_mm``, ``elapsed_s``.
        best_iteration, holdout_error_mm: of the kept weights.
        training: ``recordings`` and ``holdout`` (names), ``frames`` (at the model's rate), ``seconds``,
            ``stopped`` (``"early"`` or ``"max-iterations"``).
    """

    net: SequenceAugmenterNet
    keypoint_names: tuple[str, ...]
    marker_names: tuple[str, ...]
    config: AugmenterTrainingConfig
    log: list[dict] = field(default_factory=list)
    best_iteration: int = 0
    holdout_error_mm: float = float("nan")
    training: dict = field(default_factory=dict)


def _pad_to(window: Window, frames: int) -> Window:
    """A recording shorter than a training window (a static trial) played back and forth to ``frames``."""
    if len(window.keypoints) >= frames:
        return window
    order = np.concatenate([np.arange(len(window.keypoints)), np.arange(len(window.keypoints))[::-1]])
    index = np.resize(order, frames)
    return Window(window.keypoints[index], window.markers[index], window.height_m, window.mass_kg)


def _sample(window: Window, keypoint_names: Sequence[str], marker_names: Sequence[str],
            config: AugmenterTrainingConfig, rng: np.random.Generator,
            augmentation=None) -> tuple[np.ndarray, np.ndarray, float]:
    """Features (T, 3K+2) and targets (T, M, 3) in heights for one (augmented) window; the height used."""
    changed = augment_window(window, keypoint_names, marker_names, augmentation or config.augmentation,
                             config.rate_hz, rng)
    features, origin, rotation = input_features(changed.keypoints, keypoint_names, changed.height_m,
                                                changed.mass_kg, config.rate_hz)
    targets = to_local(changed.markers, origin, rotation, changed.height_m)
    return features, targets.astype(np.float32), changed.height_m


def _distance_loss(predicted: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Mean Euclidean distance over the finite targets. predicted (B, T, 3M), targets (B, T, M, 3)."""
    predicted = predicted.reshape(targets.shape)
    valid = torch.isfinite(targets).all(dim=-1)
    difference = torch.where(valid[..., None], predicted - torch.nan_to_num(targets), torch.zeros_like(predicted))
    distance = torch.sqrt((difference**2).sum(dim=-1) + 1e-12)
    return (distance * valid).sum() / valid.sum().clamp(min=1)


def _check(recordings: Sequence[TrainingRecording], config: AugmenterTrainingConfig) -> int:
    frames = sum(len(r.at_rate(config.rate_hz).keypoints) for r in recordings)
    if frames < config.min_frames:
        raise InvalidDataset(
            f"too little training data: {frames} frames at {config.rate_hz:g} Hz "
            f"({frames / config.rate_hz:.1f} s) in {len(recordings)} recording(s); at least {config.min_frames} "
            f"frames ({config.min_frames / config.rate_hz:.1f} s) of recordings with the markers are needed",
            frames=frames, needed_frames=config.min_frames, rate_hz=config.rate_hz)
    return frames


def train_augmenter(recordings: Sequence[TrainingRecording], keypoint_names: Sequence[str],
                    marker_names: Sequence[str], config: AugmenterTrainingConfig, *,
                    holdout: Sequence[TrainingRecording] | None = None,
                    progress: Callable[[dict], None] | None = None) -> TrainedAugmenter:
    """Train a network on ``recordings``, stopping early on the ``holdout`` recordings.

    Args:
        recordings: training recordings (keypoints in ``keypoint_names`` order, markers in ``marker_names``).
        holdout: recordings for early stopping; ``None``: the last recording when there are several, else the
            last ``holdout_fraction`` of the only one (a contiguous block of time).
        progress: called with each log record.

    Raises:
        InvalidDataset: no recording, or fewer than ``config.min_frames`` training frames (the message says
            how many are needed).
    """
    if not recordings:
        raise InvalidDataset("no training recording given")
    recordings = list(recordings)
    if holdout is None:
        if len(recordings) > 1:
            holdout = [recordings.pop()]
        else:
            first, last = recordings[0].split(config.holdout_fraction)
            recordings, holdout = [first], [last]
    frames = _check(recordings, config)
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    keypoint_names, marker_names = tuple(keypoint_names), tuple(marker_names)
    windows = [_pad_to(r.at_rate(config.rate_hz), config.window_frames) for r in recordings]
    held = [r.at_rate(config.rate_hz) for r in holdout]
    weights = np.array([len(w.keypoints) for w in windows], dtype=float)
    weights /= weights.sum()

    def batch() -> tuple[torch.Tensor, torch.Tensor]:
        features, targets = [], []
        for _ in range(config.batch_size):
            window = windows[rng.choice(len(windows), p=weights)]
            start = rng.integers(0, len(window.keypoints) - config.window_frames + 1)
            part = Window(window.keypoints[start:start + config.window_frames],
                          window.markers[start:start + config.window_frames], window.height_m, window.mass_kg)
            f, t, _ = _sample(part, keypoint_names, marker_names, config, rng)
            features.append(f)
            targets.append(t)
        return torch.from_numpy(np.stack(features)), torch.from_numpy(np.stack(targets))

    # Standardisation from augmented training windows (the inputs the network will see).
    sample_features = torch.cat([batch()[0].reshape(-1, 3 * len(keypoint_names) + 2) for _ in range(8)])
    net = SequenceAugmenterNet(sample_features.shape[1], len(marker_names), config.network,
                               anchors=torch.from_numpy(nearest_keypoints(windows)))
    net.input_mean.copy_(sample_features.mean(dim=0))
    net.input_std.copy_(sample_features.std(dim=0).clamp(min=1e-3))
    optimizer = torch.optim.AdamW(net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, config.max_iterations)
    holdout_rng = np.random.default_rng(config.seed + 1)
    held_inputs = [_corrupted(w, keypoint_names, config, holdout_rng) for w in held]

    trained = TrainedAugmenter(net, keypoint_names, marker_names, config)
    best_state, best_error, stale, losses = None, np.inf, 0, []
    started = time.perf_counter()
    stopped = "max-iterations"
    for iteration in range(1, config.max_iterations + 1):
        net.train()
        features, targets = batch()
        loss = _distance_loss(net(features), targets)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        optimizer.step()
        scheduler.step()
        losses.append(loss.item() * float(np.mean([w.height_m for w in windows])) * 1000)
        if iteration % config.eval_every == 0 or iteration == config.max_iterations:
            error = _holdout_error_mm(net, held, held_inputs, keypoint_names, config)
            record = {"iteration": iteration, "train_loss_mm": float(np.mean(losses)), "holdout_error_mm": error,
                      "elapsed_s": time.perf_counter() - started}
            losses = []
            trained.log.append(record)
            if progress is not None:
                progress(record)
            if error < best_error:
                best_error, stale, trained.best_iteration = error, 0, iteration
                best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
            else:
                stale += 1
                if stale >= config.patience:
                    stopped = "early"
                    break
    if best_state is not None:
        net.load_state_dict(best_state)
    net.eval()
    trained.holdout_error_mm = float(best_error)
    trained.training = {"recordings": [r.name for r in recordings], "holdout": [r.name for r in holdout],
                        "frames": frames, "seconds": time.perf_counter() - started, "stopped": stopped}
    return trained


def nearest_keypoints(windows: Sequence[Window]) -> np.ndarray:
    """(M,) for each marker the keypoint with the smallest median distance to it over the windows' frames
    (the network's anchors); keypoint 0 for a marker never recorded."""
    keypoints = np.concatenate([w.keypoints for w in windows])
    markers = np.concatenate([w.markers for w in windows])
    distance = np.linalg.norm(markers[:, :, None] - keypoints[:, None], axis=-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: markers a recording lacks
        median = np.nanmedian(distance, axis=0)
    return np.argmin(np.nan_to_num(median, nan=np.inf), axis=1)


def _corrupted(window: Window, keypoint_names: Sequence[str], config: AugmenterTrainingConfig,
               rng: np.random.Generator) -> np.ndarray:
    return corrupt_keypoints(window.keypoints, keypoint_names, config.augmentation, config.rate_hz, rng)


def _holdout_error_mm(net: SequenceAugmenterNet, held: Sequence[Window], inputs: Sequence[np.ndarray],
                      keypoint_names: Sequence[str], config: AugmenterTrainingConfig) -> float:
    errors = []
    for window, keypoints in zip(held, inputs, strict=True):
        predicted = run_network(net, keypoints, keypoint_names, window.height_m, window.mass_kg, config.rate_hz)
        distance = np.linalg.norm(predicted - window.markers, axis=-1)
        errors.append(distance[np.isfinite(distance)])
    return float(np.mean(np.concatenate(errors)) * 1000)


def run_network(net: SequenceAugmenterNet, keypoints: np.ndarray, keypoint_names: Sequence[str], height_m: float,
                mass_kg: float, rate_hz: float) -> np.ndarray:
    """Markers (F, M, 3) metres, Z up, for keypoints (F, K, 3) already at the network's rate ``rate_hz``."""
    features, origin, rotation = input_features(keypoints, keypoint_names, height_m, mass_kg, rate_hz)
    with torch.no_grad():
        local = net(torch.from_numpy(features)[None])[0].numpy().reshape(len(features), -1, 3)
    return to_world(local.astype(np.float64), origin, rotation, height_m)


def predict_markers(net: SequenceAugmenterNet, keypoint_names: Sequence[str], keypoints: np.ndarray,
                    time_s: np.ndarray, height_m: float, mass_kg: float, rate_hz: float) -> np.ndarray:
    """Run a trained network on a keypoint sequence at any rate.

    Args:
        keypoints: (F, K, 3) metres, Z up, in ``keypoint_names`` order, NaN where missing (gaps are filled by
            linear interpolation).
        time_s: (F,) their times.
        rate_hz: the network's rate (the sequence is resampled to it and the markers back to ``time_s``).

    Returns:
        (F, M, 3) markers, metres, Z up.

    Raises:
        InvalidTrajectories: fewer than two frames; a keypoint missing in every frame.
    """
    if len(time_s) < 2:
        raise InvalidTrajectories("the augmenter needs at least two frames of keypoints")
    grid = time_s[0] + np.arange(int(np.floor((time_s[-1] - time_s[0]) * rate_hz + 1e-9)) + 1) / rate_hz
    if grid[-1] < time_s[-1]:
        grid = np.append(grid, grid[-1] + 1.0 / rate_hz)
    filled = fill_gaps(keypoints, keypoint_names)
    markers = run_network(net, resample(filled, time_s, grid), keypoint_names, height_m, mass_kg, rate_hz)
    return resample(markers, grid, time_s)

