"""Markerless against marker-based joint kinematics, same model, marker set and OpenSim tools; IK speed.

Reference: OpenSim IK of the RRIS walking recording's own markers (``rris-walking.tsv``, at the simulated video
frames), the model scaled from ``rris-static.tsv``. Markerless: the same trial and its static trial projected
into a simulated 8-camera ring with the documented detector corruption, strategic triangulation, then the
same scaling and IK (RRIS40 marker set). The RMSE per coordinate (degrees) is over the frames both have, no
offset removed. Published anchors (ALGORITHMS.md §8, mean error against marker-based IK): video keypoints
without augmentation 9.6°, OpenCap's original augmenter 5.3°, the 2024 marker enhancer 4.1° (Falisse et al.,
IEEE TBME 2025). Real video: the peer's BODY_25B triangulation of the pose2sim demo trial through scaling
(its stillest window) and IK with the wheel's BODY_25B marker set.

Run: ``python -m anatomocap.benchmarks.kinematics [--record]``. Markerless inputs are SIMULATED.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.errors import AnatomocapError
from anatomocap.core.kinematics import Subject
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.trajectories import Trajectories
from anatomocap.kinematics.run import reference_from_markers, run_kinematics
from anatomocap.pipeline import simulate_scene_from

#: RRIS subject: not in the recording's header; a nominal adult (ScaleTool uses the mass only for inertia).
SUBJECT = Subject(1.70, 65.0)
#: The coordinates of the table (the gait report's lower body).
COORDINATES = ("pelvis_tilt", "pelvis_list", "pelvis_rotation", "hip_flexion_r", "hip_adduction_r",
               "hip_rotation_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "hip_adduction_l",
               "hip_rotation_l", "knee_angle_l", "ankle_angle_l")


def _markerless(source: Path, seed: int) -> tuple[Trajectories, Trajectories]:
    """(strategic triangulation, ground truth at the video frames) of a simulated scene of ``source``."""
    scene = simulate_scene_from(source, seed=seed)
    markers = reconstruct(scene.rig, scene.detections, "strategic").markers
    truth = scene.ground_truth
    return (Trajectories(markers.points, markers.names, markers.frame_rate, truth.time_s,
                         {**markers.metadata, "simulated": True}), truth)


def run(seed: int = 0, record: bool = False) -> dict:
    data = shared_data_dir()
    rows = {}
    with tempfile.TemporaryDirectory() as scratch:
        work = Path(scratch)
        walk, walk_truth = _markerless(data / "mocap" / "rris-walking.tsv", seed)
        static, static_truth = _markerless(data / "mocap" / "rris-static.tsv", seed)
        for name in ("ref", "ml"):
            (work / name).mkdir()
        reference, ref_summary = reference_from_markers(walk_truth, SUBJECT, static=static_truth, work=work / "ref")
        started = time.perf_counter()
        markerless = run_kinematics(walk, SUBJECT, static=static, marker_set="rris40", reference=reference,
                                    reference_label="IK of rris-walking.tsv markers", work=work / "ml")
        stage_s = time.perf_counter() - started
        rows["markerless"] = markerless.summary
        rows["reference"] = ref_summary
        video = data / "video" / "pose2sim-demo" / "reference" / "pose2sim-body25b-triangulated.trc"
        if video.is_file():
            from anatomocap.io.trc import read_trc

            (work / "video").mkdir()
            try:
                rows["video"] = run_kinematics(read_trc(video, y_up=True), SUBJECT, marker_set="body25b",
                                               work=work / "video").summary
            except AnatomocapError as exc:
                rows["video_problem"] = f"{exc.type}: {exc.detail}"
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ml = rows["markerless"]
    table = ["| coordinate | markerless RMSE (°) | reference range (°) |", "|---|---|---|"]
    for name in COORDINATES:
        rmse = ml["coordinates"][name]["rmse_deg"]
        lo, hi = rows["reference"]["coordinates"][name]["range_deg"]
        table.append(f"| {name} | {rmse:.2f} | {lo:.1f} … {hi:.1f} |")
    mean = sum(ml["coordinates"][n]["rmse_deg"] for n in COORDINATES) / len(COORDINATES)
    lines = [
        "## Kinematics: markerless against marker-based IK (SIMULATED detections of real mocap)",
        "",
        f"`python -m anatomocap.benchmarks.kinematics --seed {seed} --record` on {today()}, {machine_description()},"
        f" load average {os.getloadavg()[0]:.1f}. Model_Pose2Sim_simple.osim, RRIS40 marker set, OpenSim 4.6 "
        f"ScaleTool + MarkerPlacer + InverseKinematicsTool for both. Reference: IK of `rris-walking.tsv`'s "
        f"markers at the {ml['frames']} simulated video frames (50 fps), scaled from `rris-static.tsv`; "
        f"markerless: strategic triangulation of simulated detections (8-camera ring, default corruption, seed "
        f"{seed}) of both trials, same scaling and IK. RMSE over all frames, no offset removed.",
        "",
        *table,
        "",
        f"Mean over these {len(COORDINATES)} coordinates: **{mean:.2f}°** (published anchors, mean error against "
        "marker-based IK: video keypoints without augmentation 9.6°, OpenCap's original augmenter 5.3°, the 2024 "
        "marker enhancer 4.1°). The augmented path (OpenCap's LSTM markers from simulated wild keypoints) is not "
        "measured yet.",
        "",
        f"IK residuals: markerless mean {ml['ik_residuals_mm']['mean']} mm per marker, reference "
        f"{rows['reference']['ik_residuals_mm']['mean']} mm. Gait (markerless): right cadence "
        f"{_fmt(ml, 'right', 'cadence_steps_per_min')} steps/min, speed {_fmt(ml, 'right', 'speed_m_s')} m/s; "
        f"reference {_fmt(rows['reference'], 'right', 'cadence_steps_per_min')} steps/min, "
        f"{_fmt(rows['reference'], 'right', 'speed_m_s')} m/s.",
        "",
        f"Speed: IK of the markerless trial {ml['ik_ms_per_frame']:.2f} ms per frame, **{ml['ik_ms_per_frame']:.2f} s "
        f"per 1,000 frames** (InverseKinematicsTool.run() alone); scaling + IK + report {stage_s:.1f} s; peak "
        f"resident memory of the benchmark process {peak_mib:.0f} MiB (an upper bound of the stage's: it holds "
        f"the simulation and triangulation too).",
    ]
    if "video" in rows:
        video = rows["video"]
        lines += ["", f"Real video (pose2sim demo, the peer's BODY_25B triangulation, wheel's BODY_25B marker set): "
                  f"scaled from its stillest window ({video['static']['start_s']}–{video['static']['end_s']} s), "
                  f"{video['frames']} frames, IK residual mean {video['ik_residuals_mm']['mean']} mm. Our own "
                  "triangulation of this trial is not yet compared (no BODY_25B-named markers from our detector)."]
    if "video_problem" in rows:
        lines += ["", "Real video (pose2sim demo, the peer's BODY_25B triangulation): not scaled — "
                  f"{rows['video_problem']}."]
    text = "\n".join(lines)
    print(text)
    if record:
        record_section("kinematics", text)
    return rows


def _fmt(summary: dict, side: str, key: str) -> str:
    values = (summary["gait"].get("spatiotemporal") or {}).get(side) or {}
    stats = values.get(key)
    return f"{stats['mean']:.2f}" if stats else "n/a"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true")
    args = parser.parse_args()
    run(args.seed, args.record)


if __name__ == "__main__":
    main()
