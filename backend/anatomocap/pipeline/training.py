"""Training data and training on files: what ``anatomocap dataset build``, ``anatomocap train`` and the service's
training job run.

- :func:`build_dataset_files`: marker-based trials (calibration, mocap, one video per camera) → a dataset
  folder (:mod:`anatomocap.io.coco_dataset`), through :mod:`anatomocap.core.dataset`;
- :func:`train_files`: a dataset folder (and optionally COCO-WholeBody images) → a Keypoint R-CNN checkpoint
  (:mod:`anatomocap.io.keypoint_checkpoint`, loadable by the detection backend) and a JSON-lines loss log,
  resumable from its own checkpoint.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from anatomocap.core.dataset.build import DatasetConfig, prepare_frame
from anatomocap.core.dataset.coco import ImageRecord
from anatomocap.core.dataset.labels import VideoTiming, label_session, project_keypoints
from anatomocap.core.errors import InvalidConfig, InvalidDataset
from anatomocap.core.extras import require_torch
from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.core.timing import resample
from anatomocap.core.training.config import TrainingConfig

#: people_boxes(frames RGB) → one (P, 4) array of person boxes per frame (a person detector).
PeopleBoxes = Callable[[Sequence[np.ndarray]], list[np.ndarray]]
#: progress(what, done, total)
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class TrialFiles:
    """One marker-based trial on disk.

    Attributes:
        name: the trial's name in the dataset (image names start with it).
        calibration: the video cameras' calibration (in the mocap's frame), or None when there is none.
        mocap: the marker-based recording (C3D, TRC or Qualisys TSV).
        videos: one video per camera, named after the calibration's cameras.
        timing: exposure timing of the videos on the mocap's clock.
        marker_set: the recording's marker set (a key of ``markerset.NAME_MAPS`` or ``"auto"``).
        simulated: the videos are SIMULATED renderings (stored in the dataset's info).
    """

    name: str
    calibration: Path | None
    mocap: Path
    videos: tuple[Path, ...]
    timing: VideoTiming
    marker_set: str = "auto"
    simulated: bool = False


def people_boxes_from(detector: str, *, min_score: float = 0.5, device: str = "cpu") -> PeopleBoxes:
    """A person detector for blurring other people: ``rcnn:PATH`` (a Keypoint R-CNN checkpoint, see
    :func:`anatomocap.pipeline.detect.parse_detector`); every box scoring at least ``min_score``.

    Raises:
        InvalidConfig: another detector (MediaPipe's pose model finds one person only).
        InvalidCheckpoint: see :func:`anatomocap.pipeline.detect.parse_detector`.
    """
    from anatomocap.pipeline.detect import parse_detector

    if not detector.startswith("rcnn:"):
        raise InvalidConfig(f"people detector {detector!r}: use rcnn:PATH (a Keypoint R-CNN checkpoint); MediaPipe "
                            "finds a single person", field="people_detector")
    model = parse_detector(detector, device=device).build()

    def boxes(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
        return [people.boxes_px[people.scores >= min_score] for people in model.detect(frames)]

    return boxes


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.") or "x"


def _trial_samples(trial: TrialFiles, config: DatasetConfig, writer, people_boxes: PeopleBoxes | None,
                   progress: Progress | None) -> dict[str, Any]:
    from anatomocap.io.calibration import read_calibration
    from anatomocap.io.calibration_report import calibration_metadata
    from anatomocap.io.ground_truth import READERS, read_ground_truth
    from anatomocap.io.video import read_frames
    from anatomocap.pipeline.detect import check_videos, match_videos

    if trial.calibration is None or not Path(trial.calibration).is_file():
        raise InvalidDataset(f"trial {trial.name!r} has no calibration"
                             + (f" ({trial.calibration} does not exist)" if trial.calibration else ""),
                             trial=trial.name)
    rig = read_calibration(trial.calibration)
    markers = read_ground_truth(trial.mocap, trial.marker_set)
    physical = READERS[Path(trial.mocap).suffix.lower()](trial.mocap)
    videos = match_videos(trial.videos, rig)
    infos, warnings = check_videos(videos, rig)
    rig = rig.subset(list(videos))
    n_frames = next(iter(infos.values())).frame_count
    timing = trial.timing
    fitted = calibration_metadata(trial.calibration).get("time_offsets_s") or {}
    if fitted and not timing.camera_offsets_s:  # the calibration's fitted exposure offsets, per camera
        timing = replace(timing, camera_offsets_s={str(k): float(v) for k, v in fitted.items()})
    labels = label_session(markers, rig, timing, n_frames, config.labels)
    physical_points = resample(physical, labels.times_s).points
    kept = 0
    for camera in rig:
        view = labels.view(camera.name)
        physical_px, physical_depth = project_keypoints(physical_points, camera)
        for batch_indices, frames in read_frames(infos[camera.name], batch_size=8, step=config.frame_step):
            indices = [k for k in batch_indices if k % config.frame_step == 0]
            chosen = [frame for k, frame in zip(batch_indices, frames, strict=True) if k % config.frame_step == 0]
            boxes = people_boxes(chosen) if people_boxes is not None and chosen else [None] * len(chosen)
            for k, image, people in zip(indices, chosen, boxes, strict=True):
                sample = prepare_frame(image, camera, view, k, labels.points_world.points[k], physical_px[k],
                                       physical_depth[k], config, people_boxes_px=people)
                if sample is None:
                    continue
                cleaned, annotation = sample
                name = f"{_safe(trial.name)}/{_safe(camera.name)}/{k:06d}.png"
                writer.add(ImageRecord(file_name=name, size_px=camera.size_px, source="lab",
                                       annotations=(annotation,), camera=camera.name, frame=k, trial=trial.name),
                           cleaned)
                kept += 1
            if progress is not None:
                progress(f"{trial.name}/{camera.name}", batch_indices[-1] + 1, n_frames)
    return {"name": trial.name, "frames": n_frames, "cameras": list(rig.names), "samples": kept,
            "marker_set": markers.metadata.get("marker_set"), "simulated": trial.simulated,
            "timing": timing.to_dict(), "warnings": warnings}


def build_dataset_files(out_dir: str | os.PathLike, trials: Sequence[TrialFiles],
                        config: DatasetConfig | None = None, *, people_boxes: PeopleBoxes | None = None,
                        progress: Progress | None = None) -> dict[str, Any]:
    """Build a dataset folder from marker-based trials (written whole or not at all).

    Returns:
        The dataset's ``info``: config, trials (frames, cameras, samples kept), ``simulated``, image count.

    Raises:
        InvalidDataset: no trial, a trial without calibration, markers the config requires missing from a
            mocap, no video frame within the mocap, no sample with a labelled keypoint; ``out_dir`` exists.
        InvalidVideo: videos of different frame counts or rates, or not matching the calibration.
        UnknownMarkers: an unknown marker set, or a recording none of whose labels map to RRIS40.
    """
    from anatomocap.io.coco_dataset import dataset_writer

    config = DatasetConfig() if config is None else config
    if not trials:
        raise InvalidDataset("no trial to build a dataset from", trials=0)
    info: dict[str, Any] = {"config": config.to_dict(), "trials": [],
                            "simulated": any(t.simulated for t in trials)}
    with dataset_writer(out_dir, info) as writer:
        for trial in trials:
            info["trials"].append(_trial_samples(trial, config, writer, people_boxes, progress))
        info["images"] = len(writer.records)
    return info


@dataclass
class TrainingSummary:
    """What :func:`train_files` did."""

    checkpoint: Path
    sha256: str
    iteration: int
    config: TrainingConfig
    records: list[dict[str, float]] = field(default_factory=list)


def train_files(dataset_dir: str | os.PathLike, checkpoint: str | os.PathLike, config: TrainingConfig, *,
                preset: str = "", wild: tuple[Path, Path] | None = None, init: Path | None = None,
                resume: Path | None = None, log_path: str | os.PathLike | None = None, device: str = "cpu",
                stop_after: int | None = None, progress: Callable[[int], None] | None = None) -> TrainingSummary:
    """Train on a dataset folder, writing checkpoints (atomically) to ``checkpoint`` as the run goes.

    Args:
        dataset_dir: a folder written by :func:`build_dataset_files`.
        checkpoint: the checkpoint file to write (every ``checkpoint_every`` iterations and at the end).
        config: the schedule (ignored with ``resume``: the checkpoint's own config is used).
        preset: the preset's name, for provenance.
        wild: (COCO-WholeBody annotation file, its image folder) for the wild share of the batches.
        init: a checkpoint of the 67-keypoint model to start from (initial weights).
        resume: a checkpoint written by this function to continue.
        log_path: JSON-lines loss log to append to (default: ``checkpoint`` + ``.losses.jsonl``).
        device: ``"cpu"`` or ``"cuda"``.
        stop_after: end after this many iterations in total (resume later).
        progress: called with the iterations done at each loss record.

    Raises:
        InvalidDataset: see :func:`anatomocap.core.training.loop.train`, unreadable dataset or wild set.
        InvalidConfig: a fine-tuning schedule (head-only phase) without initial weights.
        InvalidCheckpoint: an ``init`` or ``resume`` file that is not a 67-keypoint checkpoint.
    """
    require_torch("training a detector model")
    import torch

    from anatomocap.core.detection.keypoint_rcnn import build_keypoint_rcnn
    from anatomocap.core.training.loop import train
    from anatomocap.io.coco_dataset import append_loss_record, read_dataset, read_wholebody
    from anatomocap.io.keypoint_checkpoint import load_checkpoint, save_checkpoint

    lab, info = read_dataset(dataset_dir)
    wild_source = read_wholebody(*wild) if wild is not None else None
    state = None
    if resume is not None:
        loaded = load_checkpoint(resume, keypoint_names=KEYPOINTS67)
        if not loaded.training:
            raise InvalidConfig(f"{Path(resume).name}: the checkpoint holds no training state to resume",
                                field="resume")
        model, state = loaded.model, loaded.training
        config = TrainingConfig.from_dict(state["config"])
        preset = loaded.meta.get("preset", preset)
    elif init is not None:
        model = load_checkpoint(init, keypoint_names=KEYPOINTS67).model
    else:
        if config.needs_initial_weights:
            raise InvalidConfig("this schedule fine-tunes (only the keypoint head trains before iteration "
                                f"{config.head_only_until}): give initial weights of a person-keypoint model "
                                "(--init), or use a schedule without a head-only phase", field="init")
        torch.manual_seed(config.seed)
        model = build_keypoint_rcnn(len(KEYPOINTS67))
    log = Path(log_path) if log_path is not None else Path(f"{checkpoint}.losses.jsonl")
    meta = {"preset": preset, "config": config.to_dict(), "input_min_size_px": config.min_size_px,
            "input_max_size_px": config.max_size_px, "simulated": bool(info.get("simulated", False)),
            "dataset": {"images": len(lab.records), "trials": [t.get("name") for t in info.get("trials", [])]},
            "wild_images": len(wild_source.records) if wild_source is not None else 0,
            "init": str(init) if init is not None else None}
    written: dict[str, str] = {}

    def on_checkpoint(done: int, training: dict[str, Any]) -> None:
        written["sha256"] = save_checkpoint(checkpoint, model, KEYPOINTS67, meta={**meta, "iteration": done},
                                            training=training)

    def on_record(record: dict[str, float]) -> None:
        append_loss_record(log, record)
        if progress is not None:
            progress(int(record["iteration"]))

    outcome = train(model, lab, wild_source, config, device=device, resume=state, on_record=on_record,
                    on_checkpoint=on_checkpoint, stop_after=stop_after)
    if "sha256" not in written:
        raise InvalidConfig(f"nothing to train: the run is already at iteration {outcome.iteration} of "
                            f"{config.iterations}", field="iterations")
    return TrainingSummary(Path(checkpoint), written["sha256"], outcome.iteration, config, outcome.records)
