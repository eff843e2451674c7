"""``anatomocap process``: a trial folder → detections, markers, (augmented markers,) joint centres,
(kinematics,) and a quality report, on files, without the server; the stages run in the order of the
service's stage registry (``services.stages.registry``), each through the on-files pipeline."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from anatomocap.cli.detect import CameraProgress, Detector, Device, Workers, report_detections
from anatomocap.core.errors import InvalidConfig, InvalidVideo
from anatomocap.core.triangulation_methods import DEFAULT_METHOD

if TYPE_CHECKING:
    from anatomocap.core.evaluation.report import TrialReport
    from anatomocap.core.kinematics import Subject
    from anatomocap.core.reconstruction import Reconstruction
    from anatomocap.core.trajectories import Trajectories
    from anatomocap.pipeline.detect import DetectorSpec

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")


def _find(folder: Path, what: str, suffixes: tuple[str, ...]) -> list[Path]:
    found = []
    for place in (folder, folder / what):
        if place.is_dir():
            found += sorted(p for p in place.iterdir() if p.is_file() and p.name.lower().endswith(suffixes))
    return found


def find_trial_files(folder: Path, calibration: Path | None) -> tuple[Path, list[Path]]:
    """The calibration and the videos of a trial folder (in it or in its ``calibration/`` and ``videos/``).

    Raises:
        InvalidVideo: no videos. InvalidConfig: no calibration file, or several and none chosen.
    """
    videos = _find(folder, "videos", VIDEO_SUFFIXES)
    if not videos:
        raise InvalidVideo(f"{folder}: no videos ({', '.join(VIDEO_SUFFIXES)}) in it or in {folder / 'videos'}",
                           source=str(folder))
    if calibration is None:
        candidates = _find(folder, "calibration", (".toml", ".qca.txt"))
        if len(candidates) != 1:
            listed = ": " + ", ".join(p.name for p in candidates) if candidates else ""
            raise InvalidConfig(f"{folder}: {len(candidates) or 'no'} calibration files (.toml, .qca.txt) found"
                                f"{listed}; choose one with --calibration", field="calibration")
        calibration = candidates[0]
    return calibration, videos


@dataclass
class _TrialFiles:
    """One ``process`` run: what it was asked, and what its stages have made so far. Each method named like a
    stage of the registry is that stage on files."""

    output: Path
    calibration: Path
    videos: list[Path]
    detector: DetectorSpec
    workers: int
    method: str
    augment_mode: str
    height_m: float | None
    mass_kg: float | None
    subject: Subject | None
    static: Path | None
    reconstruction: Reconstruction | None = None
    quality: TrialReport | None = None
    centres: Trajectories | None = None
    sync: str | None = None

    @property
    def sync_path(self) -> Path | None:
        """SYNC.json for the triangulation: the one given, ``sync.json`` in the output for ``auto``, None."""
        return None if self.sync is None else self.output / "sync.json" if self.sync == "auto" else Path(self.sync)

    @property
    def markers(self) -> Path:
        return self.output / "markers.trc"

    @property
    def augmented(self) -> Path:
        return self.output / "markers-augmented.trc"

    def detect(self) -> None:
        from anatomocap.pipeline.detect import detect_files

        progress = CameraProgress([v.stem for v in self.videos])
        try:
            detections = detect_files(self.calibration, self.videos, self.detector, self.output / "detections.npz",
                                      workers=self.workers, progress=progress, synchronised=self.sync is None)
        finally:
            progress.close()
        report_detections(self.output / "detections.npz", detections)
        if self.sync == "auto":
            from anatomocap.cli.sync import echo_sync
            from anatomocap.io.calibration import read_calibration
            from anatomocap.io.sync_json import write_sync
            from anatomocap.pipeline.synchronise import synchronise_detections

            result = synchronise_detections(read_calibration(self.calibration), detections)
            write_sync(result, self.sync_path)
            echo_sync(result.to_json(), str(self.sync_path))
            for warning in result.warnings:
                typer.echo(f"warning: {warning}", err=True)

    def triangulate(self) -> None:
        from anatomocap.pipeline.triangulate import triangulate_files

        self.reconstruction, self.quality = triangulate_files(self.calibration, self.output / "detections.npz",
                                                              self.markers, method=self.method,
                                                              sync_path=self.sync_path)
        if self.sync_path is not None:
            from anatomocap.cli.sync import echo_span

            echo_span(self.reconstruction.markers.metadata["synchronisation"]["span"])

    def augment(self) -> None:
        """Anatomical markers from the wild keypoints with OpenCap's augmenter, when it applies (wild keypoints
        and the subject's height and mass, or asked for), with their joint centres."""
        import numpy as np

        from anatomocap.pipeline.augment import augment_files, is_wild

        wild = is_wild(self.reconstruction.markers)
        measured = None not in (self.height_m, self.mass_kg)
        if not (self.augment_mode == "yes" or (self.augment_mode == "auto" and wild and measured)):
            if self.augment_mode == "auto" and wild:
                typer.echo("note: give --height-m and --mass-kg to add anatomical markers (OpenCap's augmenter)")
            return
        result = augment_files(self.markers, self.augmented, height_m=self.height_m, mass_kg=self.mass_kg,
                               joint_centres_path=self.output / "joint-centres.trc")
        augmented = result.augmented
        coverage = np.isfinite(augmented.markers.select(augmented.augmented_names).points).all(axis=(1, 2)).mean()
        typer.echo(f"{self.augmented}: {len(augmented.augmented_names)} markers augmented by "
                   f"{augmented.model} in {coverage:.1%} of frames")
        self.centres = result.joint_centres

    def joint_centres(self) -> None:
        """The joint centres of the markers (the augment stage's, when it ran)."""
        import numpy as np

        from anatomocap.pipeline.joint_centres import joint_centres_files

        if self.centres is None:
            self.centres = joint_centres_files(self.markers, self.output / "joint-centres.trc")
        markers = self.reconstruction.markers
        overall = self.quality.quality.overall
        typer.echo(f"{self.markers}: {markers.n_frames} frames × {len(markers.names)} keypoints ({self.method}); "
                   f"{overall.reconstructed / max(overall.n_samples, 1):.1%} reconstructed")
        complete = np.isfinite(self.centres.points).all(axis=(1, 2)).mean()
        typer.echo(f"{self.output / 'joint-centres.trc'}: {len(self.centres.names)} joint centres, all present in "
                   f"{complete:.1%} of frames")
        note = self.centres.metadata.get("joint_centres", {}).get("note")
        if note:
            typer.echo(f"note: {note}")

    def kinematics(self) -> None:
        """OpenSim scaling and IK into ``kinematics/``, when asked for (``--kinematics``)."""
        if self.subject is None:
            return
        from anatomocap.cli.kinematics import summary_lines
        from anatomocap.pipeline.kinematics.run import kinematics_files

        augmented = self.augmented.is_file()
        paths = kinematics_files(self.augmented if augmented else self.markers, self.output / "kinematics",
                                 self.subject, static_path=self.static, marker_set="lstm" if augmented else "auto")
        typer.echo(f"{paths['ik_mot']}: joint angles; {paths['summary']}: summary and gait report")
        typer.echo(summary_lines(paths["summary"]))

    def report(self) -> None:
        """The quality report of the triangulation (``quality.json``)."""
        from anatomocap.io.report_files import write_report_json

        write_report_json(self.quality, self.output / "quality.json")


def process(
    folder: Annotated[Path, typer.Argument(help="trial folder: videos (and a calibration) in it or in videos/, "
                                                 "calibration/")],
    output: Annotated[Path, typer.Option("-o", "--output", help="folder for the results")],
    calibration: Annotated[Path | None, typer.Option("--calibration", help="calibration file (default: the one "
                                                     "in the folder)")] = None,
    detector: Detector = "mediapipe",
    device: Device = "cpu",
    workers: Workers = None,
    method: Annotated[str, typer.Option("--method", help="temporal (default), strategic or weighted")] = DEFAULT_METHOD,
    augment: Annotated[str, typer.Option("--augment", help="auto: anatomical markers from wild keypoints with "
                                         "OpenCap's augmenter when --height-m and --mass-kg are given; yes: "
                                         "require it; no: never")] = "auto",
    height_m: Annotated[float | None, typer.Option("--height-m", help="the subject's height (augment)")] = None,
    mass_kg: Annotated[float | None, typer.Option("--mass-kg", help="the subject's mass (augment)")] = None,
    kinematics: Annotated[bool, typer.Option("--kinematics", help="then OpenSim scaling and IK into "
                                             "OUT/kinematics/ (needs --height-m and --mass-kg)")] = False,
    static: Annotated[Path | None, typer.Option("--static", help="static trial's markers for --kinematics "
                                                "(default: the trial's stillest standing window, else the trial "
                                                "itself)")] = None,
    sync: Annotated[str | None, typer.Option("--sync", help="cameras not started together: auto (offsets from "
                                             "the motion, OUT/sync.json) or a SYNC.json; videos of different "
                                             "lengths accepted")] = None,
) -> None:
    """One shot: detect → triangulate → (augment) → joint centres → (kinematics) → report, on a folder of
    per-camera videos."""
    from anatomocap.pipeline.detect import default_workers, parse_detector
    from anatomocap.services.choices import AUGMENT_MODES, parse_choice
    from anatomocap.services.stages.registry import STAGES

    parse_choice(augment, AUGMENT_MODES, "augment")
    if sync not in (None, "auto") and not Path(sync).is_file():
        raise InvalidConfig(f"--sync {sync}: neither 'auto' nor a SYNC.json file", field="sync")
    if augment == "yes":
        from anatomocap.core.augmentation.opencap import check_subject

        check_subject(height_m, mass_kg)
    subject = None
    if kinematics:
        from anatomocap.core.kinematics import Subject

        subject = Subject(height_m, mass_kg)
    calibration, videos = find_trial_files(folder, calibration)
    trial = _TrialFiles(output, calibration, videos, parse_detector(detector, device=device),
                        workers or default_workers(), method, augment, height_m, mass_kg, subject, static, sync=sync)
    output.mkdir(parents=True, exist_ok=True)
    for stage in STAGES:
        step = getattr(trial, stage, None)
        if step is not None:
            step()
