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

The gate (``gate_blocks`` ≥ 2; issue 29: "never worse than OpenCap, marker by marker"): a correction is kept
only where the lab's own data show that it carries over to frames it was not learnt on. Every training
recording is cut into ``gate_blocks`` contiguous blocks of time (block b holds frames ⌊b·F/B⌋ … ⌊(b+1)·F/B⌋ − 1
of each recording, its noisy copies alike); for each fold b the correction is learnt as above on the other
blocks (the pull weighing ``prior_s`` / their seconds) and every marker's error is measured on block b, with
and without it. Marker m keeps its correction only if it lowers m's error on EVERY block by more than
``gate_margin_mm``:

    keep_m  ⇔  min over folds b of ( e_b,m(0) − e_b,m(c_m^(−b)) ) > gate_margin_mm,

e the duration-weighted mean distance (mm) on block b, folds where m is never recorded left out (a marker
without any such fold is not kept). The kept markers are then learnt on all the data (the loss is a sum over
markers, so fitting them alone or all and zeroing the others is the same fit); the others stay at zero:
OpenCap's place. The held-out scenes of the benchmark are never looked at. What blocks of one recording
cannot see is a motion the lab never recorded: a static trial's blocks are alike, so its gate keeps nearly
everything (``docs/benchmarks.md``).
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
            ``elapsed_s``, ``gate`` (None without the gate, else ``blocks``, ``margin_mm``, ``kept`` and
            ``zeroed`` (marker names) and ``gain_mm`` {marker: per fold e(0) − e(c) in mm, None where absent}).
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
    frame is missing; ``seconds`` (N,) each row's share of recording time; ``block`` (N,) its block of time
    (the gate's folds)."""

    local: np.ndarray
    weights: np.ndarray
    seconds: np.ndarray
    block: np.ndarray

    def error_mm(self, offsets_m: np.ndarray) -> float:
        """The duration-weighted mean distance (mm) of the corrected markers to the recorded ones."""
        distance = np.linalg.norm(self.local - offsets_m, axis=-1)
        return float(np.sum(distance * self.weights) / self.weights.sum() * 1000)

    def marker_error_mm(self, offsets_m: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(M,) each marker's duration-weighted mean distance (mm) over ``rows`` (N,) bool; NaN where absent."""
        distance = np.linalg.norm(self.local[rows] - offsets_m, axis=-1)
        weights = self.weights[rows]
        total = weights.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, (distance * weights).sum(axis=0) / total * 1000, np.nan)


def _samples(recordings: Sequence[TrainingRecording], keypoint_names: Sequence[str], lab_markers: Sequence[str],
             names: Sequence[str], base: Augmenter, config: AugmenterTrainingConfig, draws: int,
             rng: np.random.Generator, blocks: int = 1) -> _Samples:
    index = [list(lab_markers).index(n) for n in names]
    parts = []
    for recording in recordings:
        period = recording.frame_period_s
        block = np.arange(len(recording.time_s)) * max(blocks, 1) // max(len(recording.time_s), 1)
        for draw in range(draws + 1):
            points = recording.keypoints if draw == 0 else corrupt_keypoints(
                recording.keypoints, keypoint_names, config.augmentation, 1.0 / period, rng)
            keypoints = Trajectories(points, tuple(keypoint_names), 1.0 / period, recording.time_s)
            result = base.augment(keypoints, recording.height_m, recording.mass_kg)
            base_m = result.markers.select(names).points
            rotations = marker_rotations(points, keypoint_names, names, config.segment_frames)
            targets = recording.markers[:, index]
            local = np.einsum("fmji,fmj->fmi", rotations, targets - base_m)
            usable = np.isfinite(local).all(axis=-1)
            share = period / (draws + 1)
            parts.append((np.nan_to_num(local), usable * share, np.full(len(block), share), block))
    return _Samples(*(np.concatenate([p[k] for p in parts]) for k in range(4)))


def _fit(samples: _Samples, rows: np.ndarray, keep: np.ndarray, bound_m: float, config: AugmenterTrainingConfig,
         record: Callable[[int, np.ndarray], None] | None = None) -> np.ndarray:
    """(M, 3) metres: the correction minimising the module docstring's loss over ``rows`` (N,) bool, markers
    where ``keep`` (M,) is False held at zero; ``record(iteration, offsets)`` every ``eval_every`` steps."""
    pull = config.prior_s / float(samples.seconds[rows].sum())
    local_t = torch.from_numpy(samples.local[rows])
    weights_t = torch.from_numpy(samples.weights[rows])
    mask = torch.from_numpy(keep.astype(np.float64))[:, None]
    theta = torch.zeros((samples.local.shape[1], 3), dtype=torch.float64, requires_grad=True)
    optimizer = torch.optim.Adam([theta], lr=config.learning_rate)

    def offsets(value: torch.Tensor) -> torch.Tensor:
        return mask * bound_m * value / torch.sqrt(1 + (value**2).sum(dim=-1, keepdim=True))

    for iteration in range(1, config.max_iterations + 1):
        c = offsets(theta)
        distance = torch.sqrt(((local_t - c) ** 2).sum(dim=-1) + 1e-12)
        loss = (distance * weights_t).sum() / weights_t.sum() + pull * (c**2).sum(dim=-1).mean() / bound_m
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if record is not None and (iteration % config.eval_every == 0 or iteration == config.max_iterations):
            record(iteration, offsets(theta).detach().numpy())
    return offsets(theta).detach().numpy()


def _gate(samples: _Samples, names: Sequence[str], bound_m: float, config: AugmenterTrainingConfig
          ) -> tuple[np.ndarray, dict]:
    """(M,) bool, the markers whose correction lowers their error on every held-out block by more than
    ``gate_margin_mm`` (module docstring), and the record of it (``TrainedResidual.training["gate"]``)."""
    everything = np.ones(len(names), dtype=bool)
    gains = []
    for fold in range(config.gate_blocks):
        held = samples.block == fold
        if not held.any() or held.all():
            continue
        offsets = _fit(samples, ~held, everything, bound_m, config)
        gains.append(samples.marker_error_mm(np.zeros_like(offsets), held) - samples.marker_error_mm(offsets, held))
    gain = np.array(gains).reshape(-1, len(names))
    measured = np.isfinite(gain)
    worst = np.where(measured, gain, np.inf).min(axis=0, initial=np.inf)
    keep = measured.any(axis=0) & (worst > config.gate_margin_mm)
    record = {"blocks": config.gate_blocks, "margin_mm": config.gate_margin_mm,
              "kept": [n for n, k in zip(names, keep, strict=True) if k],
              "zeroed": [n for n, k in zip(names, keep, strict=True) if not k],
              "gain_mm": {n: [None if not np.isfinite(g) else round(float(g), 2) for g in gain[:, m]]
                          for m, n in enumerate(names)}}
    return keep, record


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
    train = _samples(recordings, keypoint_names, lab_marker_names, names, base, config, config.noisy_draws, rng,
                     blocks=config.gate_blocks)
    held = (_samples(holdout, keypoint_names, lab_marker_names, names, base, config, 0, rng) if holdout else None)
    seconds = float(sum(r.frame_period_s * len(r.time_s) for r in recordings))
    bound_m = config.bound_mm / 1000
    torch.set_num_threads(config.threads)
    keep, gate = (_gate(train, names, bound_m, config) if config.gate_blocks >= 2
                  else (np.ones(len(names), dtype=bool), None))

    zero = np.zeros((len(names), 3))
    trained = TrainedResidual(ResidualCorrection.zero(names, base, config.segment_frames), tuple(keypoint_names),
                              tuple(lab_marker_names), config, base_train_error_mm=train.error_mm(zero),
                              base_holdout_error_mm=held.error_mm(zero) if held else None)

    def record(iteration: int, current: np.ndarray) -> None:
        entry = {"iteration": iteration, "train_error_mm": train.error_mm(current),
                 "holdout_error_mm": held.error_mm(current) if held else None,
                 "elapsed_s": time.perf_counter() - started}
        trained.log.append(entry)
        if progress is not None:
            progress(entry)

    final = _fit(train, np.ones(len(train.block), dtype=bool), keep, bound_m, config, record)
    trained.correction = ResidualCorrection(names, final, base.name, base.sha256, config.segment_frames)
    trained.train_error_mm = train.error_mm(final)
    trained.holdout_error_mm = held.error_mm(final) if held else None
    trained.training = {"recordings": [r.name for r in recordings], "holdout": [r.name for r in holdout],
                        "frames": frames, "seconds": seconds,
                        "not_given": [n for n in lab_marker_names if n not in names], "gate": gate,
                        "elapsed_s": time.perf_counter() - started}
    return trained
