"""``anatomocap dataset build`` (a marker-based trial → a 67-keypoint COCO training set) and ``anatomocap train``
(a training set → a Keypoint R-CNN checkpoint the detection backend loads), on files, without the server."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from anatomocap.cli.groups import command_group
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.extras import require_torch

dataset_app = command_group(help="Training sets from marker-based sessions (paper §III-B).", no_args_is_help=True)


def _required(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    if text.strip().lower() == "none":
        return ()
    return tuple(part.strip() for part in text.split(",") if part.strip())


def build_dataset(
    output: Annotated[Path, typer.Argument(help="the dataset folder to create (must not exist)")],
    videos: Annotated[list[Path], typer.Argument(help="one video per camera, named like the calibration's cameras")],
    calibration: Annotated[Path, typer.Option("--calibration", help="the video cameras' calibration, in the "
                                                                    "mocap's frame (.toml, .qca.txt)")],
    mocap: Annotated[Path, typer.Option("--mocap", help="the marker-based recording (.c3d, .trc, .tsv)")],
    marker_set: Annotated[str, typer.Option("--marker-set", help="the mocap's marker set (auto, rris, "
                                                                 "plug-in-gait, isb, biobuddy, ...)")] = "auto",
    trial: Annotated[str, typer.Option("--trial", help="the trial's name in the dataset")] = "trial",
    frame_rate: Annotated[float | None, typer.Option(help="video frame rate (default: the videos' own)")] = None,
    trigger_delay_s: Annotated[float, typer.Option(help="trigger pulse to exposure start, s")] = 0.0,
    exposure_s: Annotated[float, typer.Option(help="exposure time, s (the paper: 0.003888)")] = 0.0,
    time_offset_s: Annotated[float, typer.Option(help="mocap time of video frame 0's trigger, s")] = 0.0,
    frame_step: Annotated[int, typer.Option(help="use every n-th frame")] = 1,
    min_keypoints: Annotated[int, typer.Option(help="skip views with fewer labelled keypoints")] = 4,
    occlusion: Annotated[bool, typer.Option(help="mark markers hidden by the body (visibility 1)")] = False,
    require: Annotated[str | None, typer.Option(help="comma-separated RRIS40 markers the mocap must have, or "
                                                     "'none' (default: RRIS40 without the hand markers)")] = None,
    marker_diameter_mm: Annotated[float, typer.Option(help="the physical markers' diameter")] = 14.0,
    inpainting: Annotated[str, typer.Option(help="OpenCV inpainting: telea or ns")] = "telea",
    simulated: Annotated[bool, typer.Option(help="the videos are SIMULATED renderings (recorded in the "
                                                 "dataset)")] = False,
    people_detector: Annotated[str | None, typer.Option(help="blur other people found by rcnn:PATH (a Keypoint "
                                                             "R-CNN checkpoint); none by default")] = None,
) -> None:
    """Labels at mid-exposure, markers removed by inpainting, silhouette boxes; COCO with 67 keypoints."""
    from dataclasses import replace

    from anatomocap.core.dataset.build import DatasetConfig
    from anatomocap.core.dataset.labels import LabelConfig, VideoTiming
    from anatomocap.core.dataset.removal import MarkerMaskConfig
    from anatomocap.io.video import probe_video
    from anatomocap.pipeline.training import TrialFiles, build_dataset_files, people_boxes_from

    if not videos:
        raise InvalidConfig("give one video per camera", field="videos")
    rate = frame_rate if frame_rate is not None else probe_video(videos[0]).frame_rate
    timing = VideoTiming(frame_period_s=1.0 / rate, trigger_delay_s=trigger_delay_s, exposure_s=exposure_s,
                         time_offset_s=time_offset_s)
    labels = LabelConfig(occlusion=occlusion)
    required = _required(require)
    if required is not None:
        labels = replace(labels, required_markers=required)
    config = DatasetConfig(labels=labels, marker_mask=MarkerMaskConfig(marker_diameter_m=marker_diameter_mm / 1000),
                           inpainting=inpainting, frame_step=frame_step, min_keypoints=min_keypoints)
    files = TrialFiles(name=trial, calibration=calibration, mocap=mocap, videos=tuple(videos), timing=timing,
                       marker_set=marker_set, simulated=simulated)
    people = people_boxes_from(people_detector) if people_detector is not None else None
    info = build_dataset_files(output, [files], config, people_boxes=people)
    for entry in info["trials"]:
        typer.echo(f"{entry['name']}: {entry['samples']} images from {entry['frames']} frames × "
                   f"{len(entry['cameras'])} cameras (marker set {entry['marker_set']})")
        for warning in entry["warnings"]:
            typer.echo(f"warning: {warning}", err=True)
    typer.echo(f"dataset in {output} ({info['images']} images{', SIMULATED' if info['simulated'] else ''})")


def train(
    dataset: Annotated[Path, typer.Argument(help="a dataset folder from 'anatomocap dataset build'")],
    output: Annotated[Path, typer.Option("-o", "--output", help="the checkpoint to write (.pt)")],
    preset: Annotated[str, typer.Option(help="paper (the paper's schedule; needs --init) or small")] = "small",
    iterations: Annotated[int | None, typer.Option(help="override the preset's iterations")] = None,
    batch_size: Annotated[int | None, typer.Option(help="override the preset's batch size")] = None,
    lr: Annotated[float | None, typer.Option(help="override the preset's base learning rate")] = None,
    lab_share: Annotated[float | None, typer.Option(help="override the lab share of the batches")] = None,
    wild: Annotated[Path | None, typer.Option(help="COCO-WholeBody annotations (wild images)")] = None,
    wild_images: Annotated[Path | None, typer.Option(help="the wild images' folder")] = None,
    init: Annotated[Path | None, typer.Option(help="initial weights: a 67-keypoint checkpoint")] = None,
    resume: Annotated[Path | None, typer.Option(help="continue this checkpoint's run (its own schedule)")] = None,
    stop_after: Annotated[int | None, typer.Option(help="stop after this many iterations in total")] = None,
    device: Annotated[str, typer.Option(help="cpu or cuda[:N]")] = "cpu",
    threads: Annotated[int | None, typer.Option(help="CPU threads for torch")] = None,
    log: Annotated[Path | None, typer.Option(help="loss log, JSON lines (default: OUTPUT.losses.jsonl)")] = None,
) -> None:
    """Train the 67-keypoint Keypoint R-CNN; the checkpoint loads in 'anatomocap detect --detector rcnn:PATH'."""
    require_torch("training a detector model")
    import torch

    from anatomocap.core.training.config import preset as named_preset
    from anatomocap.pipeline.training import train_files

    if (wild is None) != (wild_images is None):
        raise InvalidConfig("--wild and --wild-images go together", field="wild")
    if threads is not None:
        torch.set_num_threads(threads)
    config = named_preset(preset).with_overrides(iterations=iterations, batch_size=batch_size, base_lr=lr,
                                                 lab_share=lab_share)
    summary = train_files(dataset, output, config, preset=preset,
                          wild=(wild, wild_images) if wild is not None else None, init=init, resume=resume,
                          log_path=log, device=device, stop_after=stop_after)
    if summary.records:
        first, last = summary.records[0], summary.records[-1]
        typer.echo(f"loss {first['loss']:.3f} at iteration {first['iteration']} → {last['loss']:.3f} at "
                   f"{last['iteration']} (keypoint loss {first['loss_keypoint']:.3f} → {last['loss_keypoint']:.3f})")
    typer.echo(f"checkpoint {summary.checkpoint} after {summary.iteration} of {summary.config.iterations} "
               f"iterations, sha256 {summary.sha256}")
