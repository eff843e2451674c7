"""The ``anatomocap`` command: every pipeline stage on files, without the server."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from anatomocap.cli.agent import agent_app
from anatomocap.cli.augment import augment as augment_command
from anatomocap.cli.augmenter import augmenter_app
from anatomocap.cli.bench import bench_app
from anatomocap.cli.calibrate import calibrate_app, calibration_app
from anatomocap.cli.dataset import build_dataset as build_dataset_command
from anatomocap.cli.dataset import dataset_app
from anatomocap.cli.dataset import train as train_command
from anatomocap.cli.detect import detect as detect_command
from anatomocap.cli.errors import fails_cleanly
from anatomocap.cli.groups import command_group
from anatomocap.cli.kinematics import kinematics as kinematics_command
from anatomocap.cli.process import process as process_command
from anatomocap.cli.service import db_app, jobs_app, serve_app, users_app, viewer_app
from anatomocap.cli.sync import sync as sync_command
from anatomocap.core.errors import InvalidConfig
from anatomocap.core.triangulation_methods import DEFAULT_METHOD

if TYPE_CHECKING:
    from tqdm import tqdm

    from anatomocap.core.triangulation import StrategicConfig

app = command_group(help="Markerless motion capture of anatomical landmarks.", no_args_is_help=True,
                  pretty_exceptions_enable=False, add_completion=False)
app.add_typer(bench_app, name="bench")
app.add_typer(users_app, name="users", help="Service users (the password is read from standard input).")
app.add_typer(db_app, name="db", help="The service's database.")
app.add_typer(calibrate_app, name="calibrate", help="Calibrate a rig: mocap-assisted (wand) or with a board.")
app.add_typer(calibration_app, name="calibration", help="Calibration quality reports.")
app.add_typer(serve_app, name="serve")
app.add_typer(viewer_app, name="viewer")
app.add_typer(jobs_app, name="jobs", help="Processing jobs of the service.")
app.add_typer(agent_app, name="agent", help="The capture agent on the rig's PC (its own settings file).")
app.add_typer(augmenter_app, name="augmenter")


app.command("detect")(fails_cleanly(detect_command))
app.command("augment")(fails_cleanly(augment_command))
app.command("process")(fails_cleanly(process_command))
app.command("sync")(fails_cleanly(sync_command))
dataset_app.command("build")(fails_cleanly(build_dataset_command))
app.add_typer(dataset_app, name="dataset")
app.command("train")(fails_cleanly(train_command))
app.command("kinematics")(fails_cleanly(kinematics_command))


class _Progress:
    """A tqdm bar fed by the pipeline's ``progress(done, total)`` callbacks; silent when not a terminal."""

    def __init__(self, description: str) -> None:
        self.description = description
        self.bar: tqdm | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            from tqdm import tqdm  # loaded by the commands that show progress, not at start-up

            self.bar = tqdm(total=total, desc=self.description, unit="frame", disable=not sys.stderr.isatty(),
                            leave=False)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _config(preset: str, acceptance_limit_mm: float | None, two_ray_multiplier: float | None) -> StrategicConfig:
    from anatomocap.core.triangulation import PRESETS, StrategicConfig

    if preset not in PRESETS:
        raise InvalidConfig(f"unknown preset {preset!r}; known: {sorted(PRESETS)}", field="preset")
    values = PRESETS[preset].to_dict()
    if acceptance_limit_mm is not None:
        values["acceptance_limit_m"] = acceptance_limit_mm / 1000.0
    if two_ray_multiplier is not None:
        values["two_ray_multiplier"] = two_ray_multiplier
    return StrategicConfig.from_dict(values)


Method = Annotated[str, typer.Option("--method", help="temporal (the default: strategic + robust smoother, "
                                     "docs/temporal-model.md), strategic (paper §III-D) or weighted (all cameras, "
                                     "eq. 2)")]
Preset = Annotated[str, typer.Option("--preset", help="parameter preset")]
Limit = Annotated[float | None, typer.Option("--acceptance-limit-mm", help="override the acceptance limit")]
Multiplier = Annotated[float | None, typer.Option("--two-ray-multiplier", help="override the 1.5 multiplier")]


@app.command()
@fails_cleanly
def triangulate(
    calibration: Annotated[Path, typer.Argument(help="calibration .toml (Pose2Sim/anipose) or .qca.txt")],
    detections: Annotated[Path, typer.Argument(help="2D detections .npz (keypoints (C, F, K, 3), ...)")],
    output: Annotated[Path, typer.Option("-o", "--output", help="markers file: .trc, .c3d or .csv (mm)")],
    method: Method = DEFAULT_METHOD,
    report: Annotated[Path | None, typer.Option("--report", help="JSON quality report")] = None,
    diagnostics: Annotated[Path | None, typer.Option("--diagnostics", help=".npz of cameras used, rays, "
                                                     "maxRayDistance per point")] = None,
    y_up: Annotated[bool, typer.Option("--y-up", help="TRC in OpenSim's Y-up axes instead of the world frame")] = False,
    preset: Preset = "paper",
    acceptance_limit_mm: Limit = None,
    two_ray_multiplier: Multiplier = None,
    sync: Annotated[Path | None, typer.Option("--sync", help="SYNC.json (anatomocap sync): cameras not started "
                                              "together, resampled to the reference camera's frames")] = None,
) -> None:
    """Triangulate 2D detections into 3D virtual markers (one column triple per keypoint; blank = no estimate)."""
    from anatomocap.cli.sync import echo_sync
    from anatomocap.pipeline.triangulate import triangulate_files

    progress = _Progress("triangulating")
    try:
        reconstruction, quality = triangulate_files(
            calibration, detections, output, method=method,
            config=_config(preset, acceptance_limit_mm, two_ray_multiplier), report_path=report,
            diagnostics_path=diagnostics, y_up=y_up, sync_path=sync, progress=progress)
    finally:
        progress.close()
    if sync is not None:
        echo_sync(reconstruction.markers.metadata["synchronisation"], str(sync))
    overall = quality.quality.overall
    typer.echo(f"{output}: {reconstruction.markers.n_frames} frames × {len(reconstruction.markers.names)} markers "
               f"({method}); {overall.reconstructed / max(overall.n_samples, 1):.1%} of points reconstructed, "
               f"mean {overall.mean_ray_count:.2f} rays, longest gap {overall.longest_gap_frames} frames")


@app.command("joint-centres")
@fails_cleanly
def joint_centres_command(
    markers: Annotated[Path, typer.Argument(help="markers file (.trc, .c3d, .csv) with RRIS40 labels")],
    output: Annotated[Path, typer.Option("-o", "--output", help="joint centres file (.trc, .c3d, .csv)")],
    hip: Annotated[str, typer.Option(help="hip rule preset: c-motion or bell-1990-abstract")] = "c-motion",
    shoulder_fraction: Annotated[float, typer.Option(help="Rab shoulder: fraction of acromion width")] = 0.17,
    y_up: Annotated[bool, typer.Option("--y-up")] = False,
) -> None:
    """Joint centres from markers: Bell & Brand hip, Rab shoulder, knee/ankle/elbow/wrist midpoints."""
    from dataclasses import replace

    from anatomocap.core.joint_centres import PRESETS as JC_PRESETS
    from anatomocap.pipeline.joint_centres import joint_centres_files

    if hip not in JC_PRESETS:
        raise InvalidConfig(f"unknown hip preset {hip!r}; known: {sorted(JC_PRESETS)}", field="hip")
    config = replace(JC_PRESETS[hip], shoulder_fraction=shoulder_fraction)
    centres = joint_centres_files(markers, output, config=config, y_up=y_up)
    typer.echo(f"{output}: {centres.n_frames} frames × {len(centres.names)} joint centres")


@app.command()
@fails_cleanly
def evaluate(
    estimate: Annotated[Path, typer.Argument(help="estimated markers (.trc, .c3d, .csv)")],
    ground_truth: Annotated[Path, typer.Argument(help="marker-based recording (.c3d, .trc, Qualisys .tsv)")],
    report: Annotated[Path | None, typer.Option("--report", help="JSON error report")] = None,
    plots: Annotated[Path | None, typer.Option("--plots", help="folder for the PNG plots")] = None,
    marker_set: Annotated[str, typer.Option(help="name map of the ground truth (auto, rris, plug-in-gait, ...)")]
    = "auto",
    time_offset_s: Annotated[float, typer.Option(help="video trigger delay + exposure/2, seconds")] = 0.0,
) -> None:
    """Errors of estimated markers against ground truth: per marker, overall, accuracy profile and AUC."""
    from anatomocap.pipeline.evaluate import evaluate_files

    result = evaluate_files(estimate, ground_truth, report_path=report, plots_dir=plots, marker_set=marker_set,
                            time_offset_s=time_offset_s)
    overall = result.markers.overall
    label = " (SIMULATED)" if result.simulated else ""
    typer.echo(f"markers{label}: mean {overall.mean_m * 1000:.1f} mm, median {overall.median_m * 1000:.1f} mm, "
               f"p95 {overall.p95_m * 1000:.1f} mm, coverage {overall.coverage:.1%}, AUC {overall.auc:.3f}")
    if result.joint_centres is not None:
        jc = result.joint_centres.errors.overall
        typer.echo(f"joint centres: mean {jc.mean_m * 1000:.1f} mm, median {jc.median_m * 1000:.1f} mm")


@app.command()
@fails_cleanly
def subsets(
    calibration: Annotated[Path, typer.Argument()],
    detections: Annotated[Path, typer.Argument()],
    ground_truth: Annotated[Path, typer.Argument()],
    report: Annotated[Path | None, typer.Option("--report", help="JSON of every combination")] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="PNG: error against number of cameras")] = None,
    method: Method = DEFAULT_METHOD,
    time_offset_s: Annotated[float, typer.Option()] = 0.0,
) -> None:
    """Camera-subset study (paper §IV-G): every combination of ≥ 2 cameras, best and worst per size."""
    import json

    from anatomocap.io._files import atomic_path
    from anatomocap.io.report_files import plot_subset_study
    from anatomocap.pipeline.evaluate import subset_study_files

    progress = _Progress("combinations")
    try:
        study = subset_study_files(calibration, detections, ground_truth, method=method,
                                   time_offset_s=time_offset_s, progress=progress)
    finally:
        progress.close()
    typer.echo("cameras  combinations  best (mean mm)                     worst (mean mm)")
    for size in study.per_size:
        typer.echo(f"{size.n_cameras:7d}  {size.n_combinations:12d}  "
                   f"{'+'.join(size.best.camera_names):24s} {size.best.stats.mean_m * 1000:8.1f}   "
                   f"{'+'.join(size.worst.camera_names):24s} {size.worst.stats.mean_m * 1000:8.1f}")
    if report is not None:
        with atomic_path(report) as tmp:
            tmp.write_text(json.dumps(study.to_dict(), indent=2), encoding="utf-8")
    if plot is not None:
        plot_subset_study(study, plot)


@app.command()
@fails_cleanly
def simulate(
    source: Annotated[str, typer.Argument(help="marker-based recording (.tsv/.c3d/.trc) or 'procedural'")],
    output: Annotated[Path, typer.Option("-o", "--output", help="folder for the scene files")],
    cameras: Annotated[int, typer.Option(help="cameras on the ring")] = 8,
    seed: Annotated[int, typer.Option(help="random seed of the corruption")] = 0,
    corruption: Annotated[str, typer.Option(help="corruption preset: default, clean, harsh")] = "default",
    frame_rate: Annotated[float, typer.Option(help="video frame rate")] = 50.0,
) -> None:
    """A SIMULATED benchmark scene: mocap projected into a virtual ring rig and corrupted like a detector."""
    from anatomocap.pipeline.simulate import simulate_scene_from, write_scene

    scene = simulate_scene_from(source, n_cameras=cameras, seed=seed, corruption=corruption,
                                frame_rate=frame_rate)
    files = write_scene(scene, output, {"source": str(source), "cameras": cameras, "seed": seed,
                                        "corruption": corruption, "frame_rate": frame_rate})
    typer.echo(f"simulated scene in {output}: {files.calibration.name}, {files.detections.name}, "
               f"{files.ground_truth.name} ({scene.detections.n_frames} frames, "
               f"{len(scene.detections.keypoint_names)} markers, {cameras} cameras)")
    if source != "procedural":
        typer.echo(f"evaluate against {files.ground_truth.name}, or against {source} with --time-offset-s "
                   f"{scene.ground_truth.time_s[0]:.6f}")


@app.command()
@fails_cleanly
def demo(
    output: Annotated[Path, typer.Option("-o", "--output", help="folder for the demo's files")] = Path("demo-out"),
    seed: Annotated[int, typer.Option()] = 0,
) -> None:
    """The whole pipeline on the built-in SIMULATED subject: simulate → triangulate → joint centres → evaluate."""
    from anatomocap.pipeline.evaluate import evaluate_files
    from anatomocap.pipeline.joint_centres import joint_centres_files
    from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from, write_scene
    from anatomocap.pipeline.triangulate import triangulate_files

    scene = simulate_scene_from(PROCEDURAL, seed=seed)
    files = write_scene(scene, output / "scene", {"source": PROCEDURAL, "cameras": 8, "seed": seed,
                                                  "corruption": "default", "frame_rate": 50.0})
    typer.echo("SIMULATED data: the built-in procedural walking subject seen by 8 virtual cameras.")
    for method in ("strategic", "weighted"):
        markers = output / f"markers-{method}.trc"
        triangulate_files(files.calibration, files.detections, markers, method=method,
                          report_path=output / f"quality-{method}.json")
        joint_centres_files(markers, output / f"joint-centres-{method}.trc")
        report = evaluate_files(markers, files.ground_truth, report_path=output / f"report-{method}.json",
                                plots_dir=output / f"plots-{method}")
        o = report.markers.overall
        typer.echo(f"{method:9s}: mean {o.mean_m * 1000:6.1f} mm, median {o.median_m * 1000:6.1f} mm, "
                   f"p95 {o.p95_m * 1000:6.1f} mm, coverage {o.coverage:6.1%}, AUC {o.auc:.3f}")
    typer.echo(f"files in {output}/ (markers TRC, joint centres, reports, plots)")


def main() -> None:  # pragma: no cover - the console script
    app()
