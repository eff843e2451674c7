"""The calibration commands: ``anatomocap calibrate mocap|board`` and ``anatomocap calibration report``.

``calibrate_app`` and ``calibration_app`` are ``typer.Typer`` apps that the main command mounts. Every command
computes everything first and writes afterwards; expected failures print one line naming the problem and
exit with status 2, leaving no file behind.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from anatomocap.cli.errors import fails_cleanly
from anatomocap.cli.groups import command_group
from anatomocap.core.errors import CalibrationFailed, InvalidConfig

if TYPE_CHECKING:
    import numpy as np

    from anatomocap.core.calibration.board import BoardSpec, IntrinsicsFit
    from anatomocap.core.calibration.mocap import MocapCalibration, WandRecording
    from anatomocap.core.calibration.quality import CalibrationReport

calibrate_app = command_group(help="Calibrate a camera rig: mocap-assisted (wand) or from a board.",
                            no_args_is_help=True)
calibration_app = command_group(help="Review calibrations.", no_args_is_help=True)


def parse_frame_ranges(text: str, n_frames: int) -> np.ndarray:
    """(F,) bool mask of ``"0-1499,2000-2499,2600"`` (inclusive ranges).

    Raises:
        InvalidConfig: malformed text or a range outside the recording.
    """
    from anatomocap.core.calibration.frames import ranges_mask

    ranges = []
    for part in (p.strip() for p in text.split(",")):
        match = re.fullmatch(r"(\d+)(?:\s*[-:]\s*(\d+))?", part)
        if not match:
            raise InvalidConfig(f"cannot read frame range {part!r}; write e.g. 0-1499,2000-2499",
                                field="fit_frames")
        first = int(match.group(1))
        ranges.append((first, int(match.group(2)) if match.group(2) else first))
    return ranges_mask(ranges, n_frames)


def fit_selection(n_frames: int, fit_fraction: float | None, fit_frames: str | None,
                  interleave: int | None) -> np.ndarray:
    """The fit frames chosen by at most one of the three options (all frames when none is given).

    Raises:
        InvalidConfig: more than one option, or what the chosen option's parser raises.
    """
    from anatomocap.core.calibration.frames import interleaved_split, leading_split

    given = [name for name, value in (("--fit-fraction", fit_fraction), ("--fit-frames", fit_frames),
                                      ("--interleave", interleave)) if value is not None]
    if len(given) > 1:
        raise InvalidConfig(f"choose one of {given}", field="fit_frames")
    if fit_frames is not None:
        return parse_frame_ranges(fit_frames, n_frames)
    if interleave is not None:
        return interleaved_split(n_frames, interleave)
    return leading_split(n_frames, 1.0 if fit_fraction is None else fit_fraction)


def _wand_from_videos(videos: Path, mocap: Path, marker: str | None, timing: tuple[float, float, float],
                      mocap_start_s: float, threshold: float) -> WandRecording:
    """Blobs of every camera's video (two passes: static mask, then blobs) paired with the mocap file."""
    from anatomocap.core.calibration.blobs import BlobConfig, detect_blobs, static_mask
    from anatomocap.core.calibration.mocap import recording_from_blobs
    from anatomocap.io.calibration_inputs import camera_media, image_size, iter_frames, read_mocap_marker

    config = BlobConfig(threshold=threshold)
    detections, sizes = [], []
    for name, source in camera_media(videos).items():
        mask = static_mask(iter_frames(source), config, camera=name)
        found = detect_blobs(iter_frames(source), config, mask=mask, camera=name)
        detections.append(found)
        sizes.append(image_size(source))
        counts = found.counts()
        typer.echo(f"{name}: {found.n_frames} frames, one blob in {counts['ok']}, none in "
                   f"{counts['no-blob']}, several in {counts['several-blobs']}, {int(mask.sum())} masked "
                   "pixels")
    points, times, label = read_mocap_marker(mocap, marker)
    return recording_from_blobs(detections, sizes, points, times - mocap_start_s, *timing,
                                metadata={"videos": str(videos), "mocap": str(mocap), "marker": label})


def _echo_fits(calibration: MocapCalibration) -> None:
    typer.echo(f"{'camera':12s} {'fx':>8s} {'fy':>8s} {'cx':>7s} {'cy':>7s} {'dt ms':>6s} {'RMS px':>6s}"
               "  inliers")
    for fit in calibration.fits:
        k = fit.camera.matrix
        typer.echo(f"{fit.camera.name:12s} {k[0, 0]:8.1f} {k[1, 1]:8.1f} {k[0, 2]:7.1f} {k[1, 2]:7.1f} "
                   f"{fit.time_offset_s * 1000:6.3f} {fit.rms_px:6.3f}  "
                   f"{fit.n_inliers}/{fit.n_correspondences}")


def _echo_held_out(report: CalibrationReport) -> None:
    if report.held_out is None:
        typer.echo("no held-out frames: fit on part of the recording (--fit-fraction 0.5, --interleave 50 or "
                   "--fit-frames) to measure the 3D error")
        return
    s = report.held_out.summary
    typer.echo(f"held-out 3D error ({s.count} frames, mocap at the nominal mid-exposure time): "
               f"mean {s.mean_mm:.2f} mm, median {s.median_mm:.2f} mm, p95 {s.p95_mm:.2f} mm")
    if report.held_out_fitted_time is not None:
        s = report.held_out_fitted_time.summary
        offset_ms = report.held_out_fitted_time.time_offset_s * 1000
        typer.echo(f"  at the fitted exposure time (+{offset_ms:.3f} ms): mean {s.mean_mm:.2f} mm, "
                   f"median {s.median_mm:.2f} mm, p95 {s.p95_mm:.2f} mm")


Output = Annotated[Path, typer.Option("-o", "--output", help="calibration .toml (Pose2Sim/anipose), metres")]
Report = Annotated[Path | None, typer.Option("--report", help="JSON calibration report")]
WAND_NPZ_HELP = ("wand .npz: centroids_px (F, C, 2), mocap_marker_mm (M, 3), camera_ids, image_size_px, "
                 "frame_period_s, trigger_to_exposure_start_s, exposure_s, mocap_rate_hz")


@calibrate_app.command("mocap")
@fails_cleanly
def calibrate_mocap_command(
    output: Output,
    centroids: Annotated[Path | None, typer.Option("--centroids", help=WAND_NPZ_HELP)] = None,
    videos: Annotated[Path | None, typer.Option(
        "--videos", help="folder: one short-exposure video per camera, named by camera")] = None,
    mocap: Annotated[Path | None, typer.Option(
        "--mocap", help="the wand marker's mocap file (.tsv, .c3d, .trc)")] = None,
    marker: Annotated[str | None, typer.Option("--marker", help="the wand marker's label in --mocap")] = None,
    frame_period: Annotated[float | None, typer.Option(
        "--frame-period", help="video trigger period, s")] = None,
    trigger_delay: Annotated[float, typer.Option(
        "--trigger-delay", help="trigger to exposure start, s")] = 0.0,
    exposure: Annotated[float, typer.Option("--exposure", help="exposure time, s")] = 0.0,
    mocap_start: Annotated[float, typer.Option(
        "--mocap-start", help="mocap time of video frame 0's trigger, s")] = 0.0,
    blob_threshold: Annotated[float, typer.Option(help="grey level of a bright pixel")] = 100.0,
    save_centroids: Annotated[Path | None, typer.Option(
        help="write the detected blobs + mocap as a wand .npz")] = None,
    fit_fraction: Annotated[float | None, typer.Option(
        help="fit on the first fraction, hold out the rest")] = None,
    fit_frames: Annotated[str | None, typer.Option(help="fit frames, e.g. 0-1499,2000-2499")] = None,
    interleave: Annotated[int | None, typer.Option(
        help="alternate blocks of N frames: fit, hold out, ...")] = None,
    preset_name: Annotated[str, typer.Option(
        "--preset", help="calibration preset (an unknown name lists the known ones)")] = "default",
    focal_px: Annotated[float | None, typer.Option(
        help="nominal focal length for the initial PnP, px")] = None,
    report: Report = None,
) -> None:
    """Mocap-assisted calibration (paper §III-A): the world frame is the mocap frame, in metres."""
    import numpy as np

    from anatomocap.core.calibration.coverage import coverage_metadata
    from anatomocap.core.calibration.mocap import calibrate_mocap, preset
    from anatomocap.core.calibration.quality import wand_report
    from anatomocap.io.calibration_inputs import read_wand_npz, write_wand_npz
    from anatomocap.io.calibration_report import write_report_json
    from anatomocap.io.calibration_toml import write_calibration_toml

    config = preset(preset_name)
    if (centroids is None) == (videos is None):
        raise InvalidConfig("give either --centroids or --videos (with --mocap and --frame-period)",
                            field="input")
    if centroids is not None:
        recording = read_wand_npz(centroids)
    else:
        if mocap is None or frame_period is None:
            raise InvalidConfig("--videos needs --mocap and --frame-period", field="mocap")
        recording = _wand_from_videos(videos, mocap, marker, (frame_period, trigger_delay, exposure),
                                      mocap_start, blob_threshold)
    fit = fit_selection(recording.n_frames, fit_fraction, fit_frames, interleave)
    matrices = None
    if focal_px is not None:
        matrices = {name: np.array([[focal_px, 0, (w - 1) / 2], [0, focal_px, (h - 1) / 2], [0, 0, 1.0]])
                    for name, (w, h) in zip(recording.camera_names, recording.image_sizes_px, strict=True)}
    calibration = calibrate_mocap(recording, config, fit, matrices)
    metadata = {**calibration.metadata(preset_name),
                "source": str(centroids if centroids is not None else videos)}
    quality = wand_report(calibration.rig, recording, fit, calibration.time_offsets_s, metadata)
    metadata["image_coverage"] = coverage_metadata(quality.image_coverage)
    if save_centroids is not None:
        write_wand_npz(recording, save_centroids)
    write_calibration_toml(calibration.rig, output, metadata)
    if report is not None:
        write_report_json(quality, report)
    _echo_fits(calibration)
    _echo_held_out(quality)
    typer.echo(f"{output}: {len(calibration.rig)} cameras, mocap frame, metres")


def _board_spec(kind: str, corners: str | None, squares: str | None, square_mm: float,
                marker_mm: float | None, dictionary: str, legacy: bool) -> BoardSpec:
    from anatomocap.core.calibration.board import BoardSpec

    def size(text: str | None, option: str) -> tuple[int, int]:
        match = re.fullmatch(r"(\d+)\s*[xX×]\s*(\d+)", text or "")
        if not match:
            raise InvalidConfig(f"{option} must look like 4x7, got {text!r}", field=option)
        return int(match.group(1)), int(match.group(2))

    if kind == "checkerboard":
        return BoardSpec.checkerboard(size(corners, "--corners"), square_mm / 1000)
    if kind == "charuco":
        if marker_mm is None:
            raise InvalidConfig("a ChArUco board needs --marker-mm", field="marker_mm")
        return BoardSpec.charuco(size(squares, "--squares"), square_mm / 1000, marker_mm / 1000, dictionary,
                                 legacy)
    raise InvalidConfig(f"unknown board {kind!r}; use checkerboard or charuco", field="board")


def _named_media(folder: Path, names: str | None) -> dict[str, Path]:
    from anatomocap.io.calibration_inputs import camera_media

    media = camera_media(folder)
    if names is None:
        return media
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    if len(wanted) != len(media):
        raise InvalidConfig(f"--camera-names gives {len(wanted)} names for the {len(media)} cameras in "
                            f"{folder} ({list(media)})", field="camera_names")
    return dict(zip(wanted, media.values(), strict=True))


def _board_intrinsics(media: dict[str, Path], spec: BoardSpec,
                      every: int) -> tuple[list[IntrinsicsFit], dict[str, np.ndarray]]:
    """Each camera's intrinsics from its board images or video, and the corners of the views each fit used
    ({camera: (N, 2) px}); a failure names the images without a board."""
    import numpy as np

    from anatomocap.core.calibration.board import IntrinsicsConfig, calibrate_intrinsics, detect_board
    from anatomocap.io.calibration_inputs import frame_names, image_size, iter_frames

    fits, corners = [], {}
    for name, source in media.items():
        views = [detect_board(frame, spec) for frame in iter_frames(source, every)]
        try:
            fit = calibrate_intrinsics(views, spec, image_size(source), name, IntrinsicsConfig())
        except CalibrationFailed as exc:
            labels = frame_names(source, every)
            missing = [labels[i] for i, v in enumerate(views) if v is None and i < len(labels)]
            raise CalibrationFailed(f"{exc.detail} [{source}; board not found in: "
                                    f"{', '.join(missing) or 'none'}]", **exc.fields) from exc
        fits.append(fit)
        corners[name] = np.concatenate([views[i].corners_px.reshape(-1, 2) for i in fit.used_views])
        k = fit.matrix
        typer.echo(f"{name}: fx {k[0, 0]:.1f} fy {k[1, 1]:.1f} cx {k[0, 2]:.1f} cy {k[1, 2]:.1f} px, RMS "
                   f"{fit.rms_px:.3f} px over {len(fit.used_views)} views (board not found in "
                   f"{len(fit.missing_views)}, dropped {len(fit.rejected_views)})")
    return fits, corners


EXTRINSICS = ("floor", "moving", "none")


@calibrate_app.command("board")
@fails_cleanly
def calibrate_board_command(
    output: Output,
    intrinsics: Annotated[Path, typer.Option(
        "--intrinsics", help="folder: per camera an image folder or a video of the board (sorted by name)")],
    board: Annotated[str, typer.Option("--board", help="checkerboard or charuco")] = "checkerboard",
    corners: Annotated[str | None, typer.Option(help="checkerboard inner corners, e.g. 4x7")] = None,
    squares: Annotated[str | None, typer.Option(help="ChArUco squares, e.g. 5x7")] = None,
    square_mm: Annotated[float, typer.Option(help="square edge, mm")] = 60.0,
    marker_mm: Annotated[float | None, typer.Option(help="ChArUco marker edge, mm")] = None,
    dictionary: Annotated[str, typer.Option(help="ChArUco dictionary")] = "DICT_4X4_50",
    legacy: Annotated[bool, typer.Option(help="ChArUco legacy pattern (OpenCV < 4.6, calib.io)")] = False,
    camera_names: Annotated[str | None, typer.Option(
        help="names for the cameras in folder order, comma-separated")] = None,
    extrinsics: Annotated[str, typer.Option(
        help="floor (one image per camera of the board on the floor), moving (synchronised board videos) "
             "or none")] = "floor",
    extrinsics_media: Annotated[Path | None, typer.Option(
        help="folder: per camera the floor image(s) or the moving-board video/images")] = None,
    every: Annotated[int, typer.Option(help="use every N-th video frame")] = 1,
    world_frame: Annotated[int | None, typer.Option(
        help="moving board: the frame whose board is the world")] = None,
    report: Report = None,
) -> None:
    """Intrinsics from board images or videos; extrinsics from a floor board or a moving board."""
    from anatomocap.core.calibration.board import detect_board, floor_extrinsics
    from anatomocap.core.calibration.bundle import BundleConfig, bundle_adjust_board
    from anatomocap.core.calibration.coverage import coverage_metadata
    from anatomocap.core.calibration.quality import board_report
    from anatomocap.core.camera import Rig
    from anatomocap.io.calibration_inputs import iter_frames
    from anatomocap.io.calibration_report import write_report_json
    from anatomocap.io.calibration_toml import write_calibration_toml

    spec = _board_spec(board, corners, squares, square_mm, marker_mm, dictionary, legacy)
    if extrinsics not in EXTRINSICS:
        raise InvalidConfig(f"unknown --extrinsics {extrinsics!r}; use one of {list(EXTRINSICS)}",
                            field="extrinsics")
    if extrinsics != "none" and extrinsics_media is None:
        raise InvalidConfig(f"--extrinsics {extrinsics} needs --extrinsics-media", field="extrinsics_media")
    if every < 1:
        raise InvalidConfig("--every must be >= 1", field="every")
    fits, corners_px = _board_intrinsics(_named_media(intrinsics, camera_names), spec, every)
    cameras = [fit.camera_at_origin() for fit in fits]
    names = [c.name for c in cameras]
    metadata = {"method": f"board-{extrinsics}", "board": spec.describe(),
                "intrinsics": {fit.camera: fit.summary() for fit in fits}}
    corners_world = None
    if extrinsics == "none":
        rig = Rig(tuple(cameras))
        rms = {fit.camera: fit.rms_px for fit in fits}
        counts = {fit.camera: len(fit.used_views) * spec.n_corners for fit in fits}
        metadata["world"] = "none: intrinsics only, every camera at the origin"
        typer.echo("intrinsics only: the cameras' poses are the identity (not a rig to triangulate with)")
    else:
        media = _named_media(extrinsics_media, camera_names)
        absent = [n for n in names if n not in media]
        if absent:
            raise CalibrationFailed(f"no extrinsics images for camera(s) {absent} in {extrinsics_media} "
                                    f"(found {list(media)})", cameras=absent)
        if extrinsics == "floor":
            views = [next((v for v in (detect_board(f, spec) for f in iter_frames(media[n], every))
                           if v is not None), None) for n in names]
            floor = floor_extrinsics(cameras, views, spec)
            rig, rms = floor.rig, floor.rms_px
            counts = {n: int(v.ids.size) for n, v in zip(names, views, strict=True)}
            metadata["world"] = "the floor board: origin at corner 0, X along its first row, Z up, metres"
            corners_world = floor.corners_world(spec)
        else:
            views = [[detect_board(f, spec) for f in iter_frames(media[n], every)] for n in names]
            bundle = bundle_adjust_board(cameras, views, spec, BundleConfig(), world_frame)
            rig, rms = bundle.rig, bundle.rms_px
            counts = {n: bundle.n_views[n] * spec.n_corners for n in names}
            corners_world = bundle.corners_world(spec)
            metadata["world"] = f"the board in frame {bundle.world_view}, metres"
    metadata["rms_px"] = rms
    quality = board_report(rig, rms, counts, corners_world, metadata, corners_px=corners_px)
    metadata["image_coverage"] = coverage_metadata(quality.image_coverage)
    write_calibration_toml(rig, output, metadata)
    if report is not None:
        write_report_json(quality, report)
    typer.echo(f"{output}: {len(rig)} cameras ({metadata['world']})")


@calibration_app.command("report")
@fails_cleanly
def calibration_report_command(
    calibration: Annotated[Path, typer.Argument(help="calibration .toml, .qca.txt, .yml/.yaml/.xml")],
    output: Annotated[Path, typer.Option(
        "-o", "--output", help="folder for calibration_report.json and camera_map.png")],
    centroids: Annotated[Path | None, typer.Option(
        help="wand .npz to measure the calibration against")] = None,
    fit_frames: Annotated[str | None, typer.Option(
        help="the frames the calibration was fitted on (default: from its metadata; the rest are held "
             "out)")] = None,
) -> None:
    """Per-camera reprojection RMS, coverage of the capture volume, cameras from above and, with a wand
    recording, the 3D error on frames held out from the fit."""
    import numpy as np

    from anatomocap.core.calibration.coverage import coverage_from_metadata
    from anatomocap.core.calibration.frames import ranges_mask
    from anatomocap.core.calibration.quality import board_report, wand_report
    from anatomocap.io.calibration import read_calibration
    from anatomocap.io.calibration_inputs import read_wand_npz
    from anatomocap.io.calibration_report import calibration_metadata, write_calibration_report
    from anatomocap.io.calibration_yaml import read_calibration_yaml

    if calibration.name.lower().endswith((".yml", ".yaml", ".xml")):
        rig = read_calibration_yaml(calibration)
    else:
        rig = read_calibration(calibration)
    metadata = calibration_metadata(calibration)
    if centroids is not None:
        recording = read_wand_npz(centroids)
        if fit_frames is not None:
            fit = parse_frame_ranges(fit_frames, recording.n_frames)
        elif metadata.get("fit_frames"):
            fit = ranges_mask(metadata["fit_frames"], recording.n_frames)
        else:
            fit = None
        report = wand_report(rig, recording, fit, metadata.get("time_offsets_s"),
                             {"calibration": str(calibration), "centroids": str(centroids), **metadata})
        used = np.ones(recording.n_frames, dtype=bool) if fit is None else fit
        points_px = {name: recording.centroids_px[used, i] for i, name in enumerate(recording.camera_names)}
    else:
        rms = {name: float(v) for name, v in metadata.get("rms_px", {}).items()}
        image = coverage_from_metadata(rig, metadata)
        known = "the image coverage is the file's" if image else "no image coverage (the file records none)"
        report = board_report(rig, rms, {}, None, {"calibration": str(calibration), **metadata},
                              notes=(f"no wand recording: no 3D error and no volume coverage (give "
                                     f"--centroids); {known}",), image=image)
        points_px = None
    written = write_calibration_report(report, output, points_px)
    typer.echo(f"{'camera':12s} {'RMS px':>7s} {'held-out px':>11s}  inliers")
    for quality in report.cameras:
        typer.echo(f"{quality.name:12s} {quality.rms_px:7.3f} {quality.held_out_rms_px:11.3f}  "
                   f"{quality.n_inliers}/{quality.n_correspondences}")
    if report.coverage is not None:
        c = report.coverage
        typer.echo(f"coverage: {c.share:.1%} of {c.n_volume_voxels} voxels ({c.voxel_m:g} m) seen by "
                   f"{c.min_cameras} cameras")
    for image in report.image_coverage:
        typer.echo(f"image coverage {image.camera}: {image.share:.0%} of the cells")
    if centroids is not None:
        _echo_held_out(report)
    for note in report.notes:
        typer.echo(f"note: {note}")
    typer.echo(", ".join(str(path) for path in written))
