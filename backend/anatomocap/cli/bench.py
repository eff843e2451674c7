"""``anatomocap bench …``: benchmarks that print their figures and, with ``--record``, rewrite their own
section of ``docs/benchmarks.md``. Each loads its benchmark module (and what that needs) only when run."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from anatomocap.cli.errors import fails_cleanly
from anatomocap.cli.groups import command_group

bench_app = command_group(help="Benchmarks that print figures (and can record them in docs/benchmarks.md).",
                        no_args_is_help=True)


@bench_app.command("accuracy")
@fails_cleanly
def bench_accuracy(
    sources: Annotated[list[str] | None, typer.Argument(help="recordings or 'procedural' (default: the RRIS "
                                                        "walking trial if present, and the procedural subject)")]
    = None,
    seeds: Annotated[int, typer.Option(help="scenes per source")] = 3,
    corruption: Annotated[str, typer.Option()] = "default",
    record: Annotated[bool, typer.Option(help="write the figures into docs/benchmarks.md")] = False,
) -> None:
    """Strategic vs weighted triangulation on simulated scenes: mean, median, p95, coverage, AUC."""
    from anatomocap.benchmarks.accuracy import default_sources, run_accuracy_benchmark

    run_accuracy_benchmark(sources or default_sources(), seeds=seeds, corruption=corruption, record=record,
                           echo=typer.echo)


@bench_app.command("temporal")
@fails_cleanly
def bench_temporal(
    sources: Annotated[list[str] | None, typer.Argument(help="recordings or 'procedural' (default: every mocap "
                                                        "recording that is here, and the procedural subject)")]
    = None,
    seeds: Annotated[int, typer.Option(help="scenes per source and corruption")] = 3,
    record: Annotated[bool, typer.Option(help="write the figures into docs/benchmarks.md")] = False,
    cost: Annotated[bool, typer.Option(help="time the temporal model on a 12,000-frame trial")] = True,
) -> None:
    """The temporal model vs paper-strategic vs weighted: errors, speed/acceleration, peak speeds, cost."""
    from anatomocap.benchmarks.temporal import default_sources, run

    run(sources or default_sources(), seeds=seeds, record=record, with_cost=cost, echo=typer.echo)


@bench_app.command("speed")
@fails_cleanly
def bench_speed(
    record: Annotated[bool, typer.Option(help="write the figures into docs/benchmarks.md")] = False,
    minutes: Annotated[float, typer.Option(help="length of the simulated trial")] = 10.0,
) -> None:
    """Strategic triangulation speed (8 cameras × 40 markers) against the straightforward implementation."""
    import subprocess

    # A process of its own: the one-thread and fresh-cache settings must come before numba is imported.
    command = [sys.executable, "-m", "anatomocap.benchmarks.speed", "--minutes", str(minutes)]
    raise typer.Exit(subprocess.call(command + ([] if record else ["--no-write"])))


@bench_app.command("detection")
def bench_detection(
    record: Annotated[bool, typer.Option(help="write the figures into docs/benchmarks.md")] = False,
    rcnn_frames: Annotated[int, typer.Option(help="frames per camera for the Keypoint R-CNN")] = 5,
    service: Annotated[bool, typer.Option(help="also the demo trial through the embedded service, process → "
                                               "succeeded")] = True,
    baseline_source: Annotated[Path | None, typer.Option(help="a checkout whose code is the service's baseline "
                                                              "(e.g. the main branch); default: this code with "
                                                              "the broker polled once a second")] = None,
    baseline_python: Annotated[Path | None, typer.Option(help="the interpreter the service's baseline runs with "
                                                              "(e.g. a virtual environment with the libraries "
                                                              "before a change)")] = None,
) -> None:
    """Detection throughput per camera (MediaPipe, Keypoint R-CNN on the CPU), the demo trial's wall time on
    files and through the embedded service."""
    from anatomocap.benchmarks import detection, service_trial

    detection.run(record, rcnn_frames)
    if service:
        service_trial.run(record, baseline_source=baseline_source, baseline_python=baseline_python)
