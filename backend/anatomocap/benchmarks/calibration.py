"""Calibration on real data: mocap-assisted calibration on the MCalib wand record, checkerboard intrinsics on
the Pose2Sim demo against its Qualisys calibration.

Run ``python -m anatomocap.benchmarks.calibration [--record]``. Mocap: each preset (``plain`` — the baseline,
a plain per-camera least-squares fit; ``paper``; ``default``) and the default until issue 17 (k1 k2 p1 p2 k3
with exposure offsets, no lens-model choice) is fitted on one part of the first 60 s and the held-out part is
triangulated (weighted ray-distance triangulation, weights 1, every camera that saw the wand) and compared
with Qualisys, for two splits in time (the first 30 s against the last 30 s, alternating 1 s blocks) and a
spatial hold-out (``SPATIAL``). The exposure offsets' effect is measured through the pipeline's own timing
(``pipeline.exposure_timed``, ``align_ground_truth``). Board: the 4×7 checkerboard images of each Pose2Sim
camera against the same camera in ``Calib_qualisys.toml``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.calibration.board import BoardSpec, calibrate_intrinsics, detect_board
from anatomocap.core.calibration.frames import central_frames, interleaved_split, leading_split
from anatomocap.core.calibration.mocap import (
    PRESETS,
    MocapCalibration,
    MocapCalibrationConfig,
    WandRecording,
    calibrate_mocap,
)
from anatomocap.core.calibration.quality import ErrorSummary, triangulate_wand, wand_error
from anatomocap.core.trajectories import Trajectories

WAND = Path("calibration/mcalib-benchmark-first60s/wand.npz")
POSE2SIM = Path("video/pose2sim-demo/calibration")
#: The Pose2Sim checkerboard (data README): inner corners and square size.
POSE2SIM_BOARD = BoardSpec.checkerboard((4, 7), 0.060)
SPLITS = {"first 30 s / last 30 s": lambda n: leading_split(n, 0.5),
          "alternating 1 s blocks": lambda n: interleaved_split(n, 50)}
#: The default until issue 17: k1 k2 p1 p2 k3 for every camera, exposure offsets, no lens-model choice.
PREVIOUS_DEFAULT = "default until now"
CONFIGS = {"plain": PRESETS["plain"], "paper": PRESETS["paper"],
           PREVIOUS_DEFAULT: MocapCalibrationConfig(distortion="k1k2p1p2k3"), "default": PRESETS["default"]}
MOCAP_PRESETS = ("plain", "paper", "default")
#: The spatial hold-out: the central part of every image (``frames.central_frames``).
CENTRAL_SHARE = 0.6
#: Within the fitted region, alternating blocks of this many frames are fitted / held out ("inside").
INSIDE_BLOCK_FRAMES = 50


def spatial_benchmark(recording: WandRecording) -> list[dict]:
    """Fit on the frames of one image region (central or outer, every other 1 s block of them), test on the
    held-out blocks of that region (inside) and on the other region (outside), at the fitted exposure time."""
    seen2 = recording.seen().sum(axis=1) >= 2
    central = central_frames(recording.centroids_px, recording.image_sizes_px, CENTRAL_SHARE) & seen2
    outer = ~central & seen2
    blocks = interleaved_split(recording.n_frames, INSIDE_BLOCK_FRAMES)
    rows = []
    for direction, region, other in (("central → outer", central, outer), ("outer → central", outer, central)):
        for name, config in CONFIGS.items():
            started = time.perf_counter()
            calibration = calibrate_mocap(recording, config, region & blocks)
            seconds = time.perf_counter() - started
            offset = calibration.mean_time_offset_s
            reference = recording.mocap_at(recording.frame_times_s + offset)
            inside = wand_error(calibration.rig, recording.centroids_px, reference, region & ~blocks, offset)
            outside = wand_error(calibration.rig, recording.centroids_px, reference, other, offset)
            rows.append({"direction": direction, "config": name, "inside": inside.summary,
                         "outside": outside.summary, "seconds": seconds, "offset_s": offset,
                         "fit_frames": int((region & blocks).sum()),
                         "models": [fit.distortion_model for fit in calibration.fits]})
    return rows


def timing_effect(recording: WandRecording, calibration: MocapCalibration, held: np.ndarray) -> dict:
    """Held-out 3D error against the mocap through the pipeline's timing: the triangulated wand as a trial's
    markers (time stamps k·T + delay + exposure/2), moved by ``pipeline.exposure_timed`` with and without the
    calibration's offsets, then ``align_ground_truth`` to the mocap."""
    from anatomocap.pipeline.evaluate import align_ground_truth
    from anatomocap.pipeline.triangulate import exposure_timed

    frames = np.flatnonzero(held)
    points, _ = triangulate_wand(calibration.rig, recording.centroids_px[frames])
    times = recording.frame_times_s[frames]
    rate = 1.0 / recording.frame_period_s
    estimate = Trajectories(points[:, None, :], ("wand",), rate, times)
    mocap = Trajectories(recording.mocap_points_world[:, None, :], ("wand",), 1.0 / recording.mocap_period_s,
                         recording.mocap_time_s)
    figures = {}
    for label, offsets in (("nominal", None), ("with offsets", calibration.time_offsets_s)):
        timed = exposure_timed(estimate, offsets, calibration.rig.names)
        truth = align_ground_truth(timed, mocap)
        errors = np.linalg.norm(timed.points[:, 0] - truth.points[:, 0], axis=1)
        figures[label] = ErrorSummary.of(errors)
    return figures


def mocap_benchmark(recording: WandRecording) -> list[dict]:
    """Every split × preset: held-out 3D error at the nominal and at the fitted exposure time."""
    rows = []
    times = recording.frame_times_s
    for split, make in SPLITS.items():
        fit = make(recording.n_frames)
        for name in MOCAP_PRESETS:
            started = time.perf_counter()
            calibration = calibrate_mocap(recording, PRESETS[name], fit)
            seconds = time.perf_counter() - started
            rig, centroids = calibration.rig, recording.centroids_px
            offset = calibration.mean_time_offset_s
            nominal = wand_error(rig, centroids, recording.mocap_at(times), ~fit)
            fitted = wand_error(rig, centroids, recording.mocap_at(times + offset), ~fit, offset)
            rows.append({"split": split, "preset": name, "seconds": seconds, "nominal": nominal.summary,
                         "fitted": fitted.summary, "offset_s": offset, "calibration": calibration,
                         "held_out_frames": int((~fit).sum())})
    return rows


def wand_speed(recording: WandRecording) -> float:
    """Mean speed of the wand at the video frames, m/s."""
    speed = np.linalg.norm(recording.mocap_velocity_at(recording.frame_times_s), axis=1)
    return float(np.nanmean(speed))


def board_benchmark(folder: Path) -> list[dict]:
    """Checkerboard intrinsics of each Pose2Sim camera against its Qualisys calibration."""
    from anatomocap.io.calibration_inputs import camera_media, iter_frames
    from anatomocap.io.calibration_toml import read_calibration_toml

    qualisys = read_calibration_toml(folder / "Calib_qualisys.toml")
    media = camera_media(folder / "intrinsics")
    rows = []
    for source, reference in zip(media.values(), qualisys, strict=True):
        frames = list(iter_frames(source))
        height, width = frames[0].shape
        views = [detect_board(frame, POSE2SIM_BOARD) for frame in frames]
        fit = calibrate_intrinsics(views, POSE2SIM_BOARD, (width, height), reference.name)
        k, q = fit.matrix, reference.matrix
        rows.append({
            "camera": reference.name, "fit": fit, "n_images": len(frames),
            "fx": k[0, 0], "cx": k[0, 2], "cy": k[1, 2], "q_fx": q[0, 0], "q_cx": q[0, 2], "q_cy": q[1, 2],
            "focal_pct": 100 * (k[0, 0] / q[0, 0] - 1), "focal_y_pct": 100 * (k[1, 1] / q[1, 1] - 1),
            "cx_pct": 100 * (k[0, 2] - q[0, 2]) / width, "cy_pct": 100 * (k[1, 2] - q[1, 2]) / height,
            "distortion": fit.distortion[:2], "q_distortion_x64": reference.distortion[:2] * 64.0})
    return rows


def run(data: Path, record: bool = False, echo: Callable[[str], None] = print) -> dict:
    """Run both parts, print them, and optionally record them in docs/benchmarks.md."""
    from anatomocap.io.calibration_inputs import read_wand_npz

    started = time.perf_counter()
    recording = read_wand_npz(data / WAND)
    mocap_rows = mocap_benchmark(recording)
    speed = wand_speed(recording)
    echo(f"{'split':24s} {'preset':8s} {'mean':>6s} {'median':>6s} {'p95':>6s}   at fitted time (mm)")
    for row in mocap_rows:
        n, f = row["nominal"], row["fitted"]
        echo(f"{row['split']:24s} {row['preset']:8s} {n.mean_mm:6.2f} {n.median_mm:6.2f} {n.p95_mm:6.2f}   "
             f"{f.mean_mm:6.2f} {f.median_mm:6.2f} {f.p95_mm:6.2f} (+{row['offset_s'] * 1000:.3f} ms)")
    first_split = next(iter(SPLITS))
    by_preset = {r["preset"]: r["calibration"] for r in mocap_rows if r["split"] == first_split}
    offset_ms = by_preset["default"].mean_time_offset_s * 1000
    echo(f"mean wand speed {speed:.2f} m/s × mean fitted offset {offset_ms:.3f} ms = "
         f"{speed * offset_ms:.2f} mm")
    timing = timing_effect(recording, by_preset["default"], ~SPLITS[first_split](recording.n_frames))
    echo("through the pipeline's timing: " + ", ".join(f"{k} {v.mean_mm:.2f} mm" for k, v in timing.items()))
    spatial_rows = spatial_benchmark(recording)
    for row in spatial_rows:
        i, o = row["inside"], row["outside"]
        echo(f"{row['direction']} {row['config']:18s} inside {i.mean_mm:.2f}/{i.p95_mm:.2f} outside "
             f"{o.mean_mm:.2f}/{o.p95_mm:.2f} mm (ratio {o.mean_mm / i.mean_mm:.2f}) {row['models']}")
    board_rows = board_benchmark(data / POSE2SIM)
    for row in board_rows:
        echo(f"{row['camera']}: fx {row['fx']:.1f} vs {row['q_fx']:.1f} ({row['focal_pct']:+.2f} %), "
             f"cx {row['cx']:.1f} vs {row['q_cx']:.1f} ({row['cx_pct']:+.2f} % of width), "
             f"cy {row['cy']:.1f} vs {row['q_cy']:.1f} ({row['cy_pct']:+.2f} % of height), "
             f"RMS {row['fit'].rms_px:.3f} px, {len(row['fit'].used_views)}/{row['n_images']} images")
    elapsed = time.perf_counter() - started
    if record:
        record_section("calibration", _markdown(recording, mocap_rows, by_preset, speed, board_rows, elapsed,
                                                spatial_rows, timing))
    return {"mocap": mocap_rows, "board": board_rows, "wand_speed_m_s": speed, "spatial": spatial_rows,
            "timing": timing}


def _spatial_markdown(rows: list[dict], timing: dict) -> list[str]:
    lines = [
        "### Spatial hold-out: does the lens model extrapolate?",
        "",
        f"*Central* frames: the wand's blob lies within the central {CENTRAL_SHARE:.0%} of the half-width and "
        "half-height of every image that saw it (`frames.central_frames`); *outer*: the other frames seen by "
        f">= 2 cameras. Each configuration is fitted on every other {INSIDE_BLOCK_FRAMES}-frame block of one "
        "region; *inside* is the error on that region's held-out blocks, *outside* on the other region; 3D "
        "error of the triangulated wand against Qualisys at the calibration's fitted exposure time (the "
        "nominal time for `plain` and `paper`), mm. *Default until now*: k1 k2 p1 p2 k3 on every camera with "
        "exposure offsets. `default` chooses each camera's lens model by a spatial hold-out inside its fit "
        "points (`mocap.choose_distortion`).",
        "",
        "| fit → test | configuration | fit frames | inside mean | inside p95 | outside mean | outside p95 | "
        "outside / inside | lens models | fit s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        i, o = row["inside"], row["outside"]
        models = ", ".join(f"{m} ×{row['models'].count(m)}" for m in dict.fromkeys(row["models"]))
        lines.append(f"| {row['direction']} | {row['config']} | {row['fit_frames']} | {i.mean_mm:.2f} | "
                     f"{i.p95_mm:.2f} | {o.mean_mm:.2f} | {o.p95_mm:.2f} | {o.mean_mm / i.mean_mm:.2f} | "
                     f"{models} | {row['seconds']:.0f} |")
    nominal, timed = timing["nominal"], timing["with offsets"]
    lines += [
        "",
        "Exposure offsets through the pipeline's own timing (first 30 s / last 30 s, `default`): the held-out "
        "wand triangulated as a trial's markers, time-stamped by `pipeline.exposure_timed` and aligned with "
        f"the mocap by `align_ground_truth`: nominal time stamps {nominal.mean_mm:.2f} mm mean "
        f"({nominal.p95_mm:.2f} p95), with the calibration's offsets {timed.mean_mm:.2f} mm "
        f"({timed.p95_mm:.2f} p95).",
        "",
        "How the candidates were found (a scratch experiment on 2026-12-17, not rerun by this script: every "
        "camera with one model, exposure offsets, fitted on all central frames, outside mean / p95 mm): no "
        "distortion 47.3 / 123; k1 21.8 / 107; k1 p1 p2 19.2 / 92; k1 k2 3.47 / 14.3; k1 k2 p1 p2 k3 2.42 / "
        "9.1; k1 k2 p1 p2 k4 3.73 / 18.3; k1 k2 k4 7.16 / 36.7; k4 alone 5.31 / 17.9; k1 k4 0.76 / 1.64. "
        "Fewer polynomial coefficients extrapolate worse, not better, on these lenses; the rational k1 k4 — "
        "(1 + k1 r²) / (1 + k4 r²), which tends to a constant instead of growing like a polynomial — is the "
        "one that stays close. The per-camera choice adds the other candidates for lenses and data where "
        "they extrapolate better on the held-out ring of the camera's own points.",
    ]
    return lines


def _mocap_markdown(recording: WandRecording, rows: list[dict], by_preset: dict[str, MocapCalibration],
                    speed: float) -> list[str]:
    plain, default = by_preset["plain"], by_preset["default"]
    lines = [
        f"### Mocap-assisted calibration, MCalib wand record (first {recording.n_frames} frames, "
        f"{recording.n_cameras} cameras, {recording.image_sizes_px[0][0]}×{recording.image_sizes_px[0][1]})",
        "",
        "Fit on one part, triangulate the held-out part (weighted ray-distance triangulation, weights 1, "
        "every camera that saw the wand) and compare with Qualisys. *Nominal*: the mocap interpolated to "
        f"the nominal mid-exposure time t_k = {recording.frame_period_s:g}·k + "
        f"{recording.trigger_delay_s * 1e6:.2f} µs + {recording.exposure_s * 1e6 / 2:.0f} µs (the data's "
        "contract). *Fitted time*: at t_k plus the mean of the cameras' exposure offsets fitted on the fit "
        "frames. `plain` is the baseline (per-camera least squares, k1 k2 p1 p2, no outlier rejection, "
        "nominal timing); `paper` adds the soft-L1 loss and outlier rejection; `default` adds a per-camera "
        "exposure time offset and chooses each camera's lens model by a spatial hold-out (below).",
        "",
        "| split | held-out frames | preset | mean mm | median mm | p95 mm | fitted time: mean | median | "
        "p95 | offset ms | fit s |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        n, f = row["nominal"], row["fitted"]
        lines.append(f"| {row['split']} | {row['held_out_frames']} | {row['preset']} | {n.mean_mm:.2f} | "
                     f"{n.median_mm:.2f} | {n.p95_mm:.2f} | {f.mean_mm:.2f} | {f.median_mm:.2f} | "
                     f"{f.p95_mm:.2f} | {row['offset_s'] * 1000:.3f} | {row['seconds']:.1f} |")
    lines += ["", f"Per camera ({next(iter(SPLITS))} split): inlier reprojection RMS and the fitted exposure "
              "offset.", "",
              "| camera | plain RMS px | default RMS px | default offset ms | fx px | fy px | cx px | "
              "cy px |",
              "|---|---|---|---|---|---|---|---|"]
    for p, d in zip(plain.fits, default.fits, strict=True):
        k = d.camera.matrix
        lines.append(f"| {d.camera.name} | {p.rms_px:.3f} | {d.rms_px:.3f} | {d.time_offset_s * 1000:.3f} | "
                     f"{k[0, 0]:.1f} | {k[1, 1]:.1f} | {k[0, 2]:.1f} | {k[1, 2]:.1f} |")
    offsets_ms = [fit.time_offset_s * 1000 for fit in default.fits]
    mean_ms = default.mean_time_offset_s * 1000
    worst = int(np.argmax([fit.rms_px for fit in plain.fits]))
    lines += [
        "",
        f"What limits the figure against the nominal time: the cameras expose {min(offsets_ms):.2f}–"
        f"{max(offsets_ms):.2f} ms later than the nominal model says, and the wand moves at {speed:.2f} m/s "
        f"on average: {mean_ms:.2f} ms × {speed:.2f} m/s ≈ {speed * mean_ms:.2f} mm of bias along the "
        "motion, which no static calibration removes (the `plain` fit absorbs the offsets into biased poses "
        "and lands at about the same error). Modelling the offsets lowers the worst camera's RMS from "
        f"{plain.fits[worst].rms_px:.2f} to {default.fits[worst].rms_px:.2f} px; against the mocap at the "
        "rig's fitted exposure time the held-out error is the 'fitted time' figure. What remains there is "
        "blob-centre noise (≈0.3 mm per ray at 4 m for 0.13 px) and Qualisys noise. A joint refinement of "
        "all cameras with the 3D points free under a mocap prior (σ 0.1–1 mm) changed the held-out error by "
        "less than 0.002 mm in a scratch experiment, so the per-camera fits with the mocap fixed are kept "
        "(with the 3D points fixed nothing couples the cameras). The in-record split is optimistic beside "
        "the authors' 1.36 mm, which calibrates on separate records.",
    ]
    return lines


def _board_markdown(rows: list[dict]) -> list[str]:
    lines = [
        "### Checkerboard intrinsics, Pose2Sim demo, against its Qualisys calibration",
        "",
        "4×7 inner corners, 60 mm squares, portrait images (1088×1920, as the Qualisys `size`); k1 k2 p1 p2; "
        "corner search at ≤ 1000 px, then `cornerSubPix` at full resolution. Δf in % of the Qualisys focal "
        "length; Δcx, Δcy in % of the image width / height. Test tolerance "
        "(tests/core/calibration/test_board.py): focal within 2 %, principal point within 5 % of the image "
        "side.",
        "",
        "| camera | images used | RMS px | fx | Qualisys fx | Δf | cx | Qualisys cx | Δcx | cy | "
        "Qualisys cy | Δcy | k1, k2 | Qualisys k1, k2 × 64 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        fit = row["fit"]
        lines.append(
            f"| {row['camera']} | {len(fit.used_views)}/{row['n_images']} | {fit.rms_px:.3f} | "
            f"{row['fx']:.1f} | {row['q_fx']:.1f} | {row['focal_pct']:+.2f} % | {row['cx']:.1f} | "
            f"{row['q_cx']:.1f} | {row['cx_pct']:+.2f} % | {row['cy']:.1f} | {row['q_cy']:.1f} | "
            f"{row['cy_pct']:+.2f} % | {row['distortion'][0]:.3f}, {row['distortion'][1]:.3f} | "
            f"{row['q_distortion_x64'][0]:.3f}, {row['q_distortion_x64'][1]:.3f} |")
    focal = max(max(abs(r["focal_pct"]), abs(r["focal_y_pct"])) for r in rows)
    dcx = [r["cx"] - r["q_cx"] for r in rows]
    dcy = [r["cy"] - r["q_cy"] for r in rows]
    lines += [
        "",
        f"Focal lengths agree within {focal:.2f} %; cx − Qualisys cx ranges {min(dcx):+.0f} to "
        f"{max(dcx):+.0f} px and cy − Qualisys cy {min(dcy):+.0f} to {max(dcy):+.0f} px: a handful of nearly "
        "frontal views constrains the principal point weakly. The board's k1, k2 agree with the Qualisys file's "
        "values as written (the last column is the TOML's ÷64 values × 64; cam_03's k2 aside), and 64× smaller "
        "ones would be a lens without distortion: `io/calibration_qca.py` reads the distortion as written by "
        "default, Pose2Sim's ÷64 is `distortion_reading=\"pose2sim\"`, and the demo's Pose2Sim-written "
        "`Calib_qualisys.toml` holds distortion 64× too small.",
    ]
    return lines


def _markdown(recording, mocap_rows, by_preset, speed, board_rows, elapsed, spatial_rows, timing) -> str:
    return "\n".join([
        "## Calibration on real data",
        "",
        f"`python -m anatomocap.benchmarks.calibration --record` on {today()}, {machine_description()}; "
        f"{elapsed:.0f} s.",
        "",
        *_mocap_markdown(recording, mocap_rows, by_preset, speed),
        "",
        *_spatial_markdown(spatial_rows, timing),
        "",
        *_board_markdown(board_rows),
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    parser.add_argument("--data", type=Path, default=None, help="the shared data folder")
    args = parser.parse_args()
    run(args.data or shared_data_dir(), record=args.record)


if __name__ == "__main__":
    main()
