"""``anatomocap sync``: cameras that were not started together → their time offsets (SYNC.json), from the
person's own motion (docs/synchronisation.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from anatomocap.cli.detect import CameraProgress, Detector, Device, Workers

MaxOffset = Annotated[float, typer.Option("--max-offset-s", help="refuse offsets beyond ± this, seconds")]
Reference = Annotated[str | None, typer.Option("--reference", help="the reference camera (default: the first "
                                               "of the calibration)")]


def sync(
    inputs: Annotated[list[Path], typer.Argument(help="one detections .npz, or one video per camera named like "
                                                      "the calibration's cameras (lengths may differ)")],
    calibration: Annotated[Path, typer.Option("--calibration", help="calibration .toml or .qca.txt")] = ...,
    output: Annotated[Path, typer.Option("-o", "--output", help="SYNC.json")] = ...,
    reference: Reference = None,
    max_offset_s: MaxOffset = 2.0,
    detections: Annotated[Path | None, typer.Option("--detections", help="keep the videos' detections here "
                                                    "(.npz)")] = None,
    detector: Detector = "mediapipe",
    device: Device = "cpu",
    workers: Workers = None,
) -> None:
    """Each camera's time offset against a reference camera from the person's motion: whole frames, then
    sub-frame from the calibrated rays; writes SYNC.json (offsets_s, confidence, frame_rates, method)."""
    from anatomocap.core.synchronisation import SyncConfig
    from anatomocap.pipeline.detect import default_workers, parse_detector
    from anatomocap.pipeline.synchronise import synchronise_files

    videos = not (len(inputs) == 1 and inputs[0].name.endswith(".npz"))
    progress = CameraProgress([p.stem for p in inputs]) if videos else None
    try:
        result = synchronise_files(calibration, inputs, output, config=SyncConfig(max_offset_s=max_offset_s),
                                   reference=reference,
                                   detector=parse_detector(detector, device=device) if videos else None,
                                   detections_path=detections, workers=workers or default_workers(),
                                   progress=progress)
    finally:
        if progress is not None:
            progress.close()
    echo_sync(result.to_json(), str(output))
    for warning in result.warnings:
        typer.echo(f"warning: {warning}", err=True)


def echo_sync(document: dict, where: str) -> None:
    """One line per camera: offset in ms and frames, confidence."""
    typer.echo(f"{where}: offsets against {document['reference']!r}")
    for camera, offset in document["offsets_s"].items():
        rate = document["frame_rates"][camera]
        typer.echo(f"  {camera}: {offset * 1000:+8.2f} ms ({offset * rate:+.2f} frames at {rate:.3f} fps), "
                   f"confidence {document['confidence'][camera]:.2f}")
    if document.get("span"):
        echo_span(document["span"])


def echo_span(span: dict) -> None:
    """The reference frames kept and each camera's frames dropped before and after them."""
    typer.echo(f"  span kept: reference frames {span['first_frame']}–{span['last_frame']}; frames dropped "
               "(before, after): " + ", ".join(f"{c} {b}/{a}" for c, (b, a) in span["dropped_frames"].items()))
