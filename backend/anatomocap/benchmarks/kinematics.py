"""Markerless against marker-based joint kinematics, same model, marker set and OpenSim tools; IK speed.

Reference: OpenSim IK of the RRIS walking recording's own markers (``rris-walking.tsv``, at the simulated video
frames), the model scaled from ``rris-static.tsv``. Markerless: the same trial and its static trial projected
into a simulated 8-camera ring with the documented detector corruption, strategic triangulation, then the
same scaling and IK (RRIS40 marker set). The RMSE per coordinate (degrees) is over the frames both have, no
offset removed. Published anchors (ALGORITHMS.md §8, mean error against marker-based IK): video keypoints
without augmentation 9.6°, OpenCap's original augmenter 5.3°, the 2024 marker enhancer 4.1° (Falisse et al.,
IEEE TBME 2025). Augmented: OpenCap's LSTM augmenter on the strategic triangulation of simulated wild-keypoint
detections, IK with OpenCap's ``Markers_LSTM.xml``. Real video: our strategic triangulation of the peer's own
2D BODY_25B keypoints of the pose2sim demo trial against the peer's triangulation, both through the same
scaling and IK with the wheel's BODY_25B marker set (agreement per coordinate).

Run: ``python -m anatomocap.benchmarks.kinematics [--record]``. Markerless RRIS inputs are SIMULATED.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.errors import AnatomocapError
from anatomocap.core.kinematics import Subject
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.trajectories import Trajectories
from anatomocap.pipeline.kinematics.run import reference_from_markers, run_kinematics
from anatomocap.pipeline.simulate import simulate_scene_from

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


def _augmented(source: Path, seed: int) -> Trajectories:
    """OpenCap's augmenter on the strategic triangulation of simulated wild-keypoint detections of ``source``
    (``core/synthetic/wild_keypoints.py``), on the recording's clock."""
    from anatomocap.core.synthetic.corruption import CorruptionModel
    from anatomocap.core.synthetic.wild_keypoints import simulate_wild_scene
    from anatomocap.pipeline.augment import augment_trajectories
    from anatomocap.pipeline.simulate import source_trajectories

    wild = simulate_wild_scene(source_trajectories(source), None, CorruptionModel.preset("default"), seed)
    keypoints = reconstruct(wild.scene.rig, wild.scene.detections, "strategic").markers
    keypoints = Trajectories(keypoints.points, keypoints.names, keypoints.frame_rate, wild.anatomical.time_s,
                             {**keypoints.metadata, "simulated": True})
    return augment_trajectories(keypoints, SUBJECT.height_m, SUBJECT.mass_kg).augmented.markers


#: The pose2sim demo's participant mass (its Config.toml; the height there is 'auto').
VIDEO_SUBJECT = Subject(1.72, 70.0)


def _video_agreement(data: Path, work: Path) -> dict:
    """Our strategic triangulation of the peer's own 2D BODY_25B keypoints of the pose2sim demo trial against
    the peer's triangulation, both through the same scaling (the whole trial: the subject never stands still)
    and IK with the wheel's BODY_25B marker set: RMSE per coordinate."""
    import zipfile

    from anatomocap.core.kinematics import coordinate_summary
    from anatomocap.io.calibration import read_calibration
    from anatomocap.io.trc import read_trc
    from anatomocap.pipeline.detect import openpose_detections
    from anatomocap.pipeline.kinematics.marker_sets import body25b_named

    demo = data / "video" / "pose2sim-demo"
    with zipfile.ZipFile(demo / "reference" / "pose2sim-body25b-2d-associated-openpose-json.zip") as archive:
        archive.extractall(work / "json")
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    folders = sorted(p for p in (work / "json").iterdir() if p.is_dir())
    detections = openpose_detections(calibration, folders, work / "det.npz", frame_rate=60.0)
    ours = body25b_named(reconstruct(read_calibration(calibration), detections, "strategic").markers)
    peer = read_trc(demo / "reference" / "pose2sim-body25b-triangulated.trc", y_up=True)
    n = min(ours.n_frames, peer.n_frames)
    ours = Trajectories(ours.points[:n], ours.names, ours.frame_rate, ours.time_s[:n])
    peer = Trajectories(peer.points[:n], peer.names, peer.frame_rate, ours.time_s[:n])   # frame k ↔ frame k
    summaries = {}
    for label, markers in (("ours", ours), ("peer", peer)):
        (work / label).mkdir()
        summaries[label] = run_kinematics(markers, VIDEO_SUBJECT, static=markers, marker_set="body25b",
                                          work=work / label)
    agreement = coordinate_summary(summaries["ours"].ik.angles, summaries["peer"].ik.angles)
    return {"agreement": agreement, "ours": summaries["ours"].summary, "peer": summaries["peer"].summary}


def _fresh_process_peak(markers: Trajectories, static: Trajectories, work: Path) -> dict:
    """Peak resident memory (MiB) and wall time (s) of ``kinematics_files`` on these trials in a fresh Python
    process that imports only the kinematics modules (the stage's computation, without the service or the
    command's other imports)."""
    from anatomocap.io.trc import write_trc

    work.mkdir()
    write_trc(markers, work / "walk.trc")
    write_trc(static, work / "static.trc")
    code = ("import sys; from pathlib import Path; from anatomocap.core.kinematics import Subject; "
            "from anatomocap.pipeline.kinematics.run import kinematics_files; "
            "kinematics_files(Path(sys.argv[1]), Path(sys.argv[2]), Subject(float(sys.argv[4]), "
            "float(sys.argv[5])), static_path=Path(sys.argv[3]))")
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", code, str(work / "walk.trc"), str(work / "out"), str(work / "static.trc"),
                    str(SUBJECT.height_m), str(SUBJECT.mass_kg)], check=True, capture_output=True)
    return {"seconds": time.perf_counter() - started,
            "peak_mib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}


def _anatomical_only(trial: Path, static_trial: Path, seed: int, work: Path) -> dict:
    """Markerless (anatomical markers) against marker-based IK of another recording with its static trial."""
    walk, walk_truth = _markerless(trial, seed)
    static, static_truth = _markerless(static_trial, seed)
    for name in ("ref", "ml"):
        (work / name).mkdir(parents=True)
    reference, _ = reference_from_markers(walk_truth, SUBJECT, static=static_truth, work=work / "ref")
    return run_kinematics(walk, SUBJECT, static=static, marker_set="rris40", reference=reference,
                          work=work / "ml").summary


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
        rows["command"] = _fresh_process_peak(walk, static, work / "command")
        (work / "aug").mkdir()
        rows["augmented"] = run_kinematics(
            _augmented(data / "mocap" / "rris-walking.tsv", seed), SUBJECT,
            static=_augmented(data / "mocap" / "rris-static.tsv", seed), marker_set="lstm", reference=reference,
            reference_label="IK of rris-walking.tsv markers", work=work / "aug").summary
        rows["biobuddy"] = _anatomical_only(data / "mocap" / "biobuddy-right-hip.c3d",
                                            data / "mocap" / "biobuddy-static.c3d", seed, work / "biobuddy")
        (work / "video").mkdir()
        try:
            rows["video"] = _video_agreement(data, work / "video")
        except AnatomocapError as exc:
            rows["video_problem"] = f"{exc.type}: {exc.detail}"
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ml, aug, video = rows["markerless"], rows["augmented"], rows.get("video")
    bio = rows["biobuddy"]
    table = ["| coordinate | RRIS walk, anatomical markers: RMSE (°) | RRIS walk, augmented (OpenCap LSTM): RMSE (°) "
             "| augmented: bias (°) | RRIS reference range (°) | biobuddy hip movements, anatomical: RMSE (°) "
             "| real video, ours vs peer: RMSE (°) |", "|---|---|---|---|---|---|---|"]
    for name in COORDINATES:
        lo, hi = rows["reference"]["coordinates"][name]["range_deg"]
        agree = video["agreement"][name]["rmse_deg"] if video else None
        agree_text = "n/a" if agree is None else f"{agree:.2f}"
        table.append(f"| {name} | {ml['coordinates'][name]['rmse_deg']:.2f} | "
                     f"{aug['coordinates'][name]['rmse_deg']:.2f} | {aug['coordinates'][name]['bias_deg']:+.2f} | "
                     f"{lo:.1f} … {hi:.1f} | {bio['coordinates'][name]['rmse_deg']:.2f} | {agree_text} |")
    video_mean = f"**{_mean(video['agreement']):.2f}**" if video else "n/a"
    table.append(f"| **mean** | **{_mean(ml['coordinates']):.2f}** | **{_mean(aug['coordinates']):.2f}** | | | "
                 f"**{_mean(bio['coordinates']):.2f}** | {video_mean} |")
    lines = [
        "## Kinematics: markerless against marker-based IK",
        "",
        f"`python -m anatomocap.benchmarks.kinematics --seed {seed} --record` on {today()}, {machine_description()},"
        f" load average {os.getloadavg()[0]:.1f}. Model_Pose2Sim_simple.osim and OpenSim 4.6 ScaleTool + "
        "MarkerPlacer + InverseKinematicsTool throughout. Reference: IK of `rris-walking.tsv`'s own markers "
        f"(RRIS40 set) at the {ml['frames']} simulated video frames (50 fps), scaled from `rris-static.tsv`. "
        "Anatomical markers: strategic triangulation of SIMULATED anatomical detections (8-camera ring, default "
        f"corruption, seed {seed}) of both trials, RRIS40 set. Augmented: SIMULATED wild-keypoint detections of "
        "both trials (`core/synthetic/wild_keypoints.py`), strategic triangulation, OpenCap's LSTM augmenter "
        "v0.3, OpenCap's `Markers_LSTM.xml` set. RMSE over all frames, no offset removed. Real video: the "
        "pose2sim demo trial (real, 4 cameras, 100 frames at 60 fps), our strategic triangulation of the peer's "
        "own 2D BODY_25B keypoints against the peer's triangulation, both scaled from the whole trial (the "
        "subject never stands still) and solved with the wheel's BODY_25B set: agreement, not accuracy. "
        "biobuddy: `biobuddy-right-hip.c3d` with `biobuddy-static.c3d`, anatomical markers as for RRIS. Not "
        "measured: `bmc-walk1.trc` (a walk without a static trial or a standing window) and "
        "`pig-stairs-movement.c3d` (Plug-in Gait lacks the medial knee, ankle and 5th metatarsal markers the "
        "RRIS40 set needs).",
        "",
        *table,
        "",
        "Published anchors (mean error against marker-based IK, ALGORITHMS.md §8): video keypoints without "
        "augmentation 9.6°, OpenCap's original augmenter 5.3°, the 2024 marker enhancer 4.1°. Our figures come "
        "from simulated detections of one subject's real motion and are not comparable one to one: the "
        "simulated detector errs by the documented corruption model only (no soft-tissue or clothing effects, "
        "the camera model is exact). The augmented path's error is mostly a constant offset at the knees and "
        "ankles (bias column; the spread about it is ≈ 5°): scaling from the walking trial instead of the T-pose "
        "static, or without the MarkerPlacer, did not remove it in a check by hand on seed 0. The "
        "synthetic wild keypoints are true joint centres (`core/synthetic/wild_keypoints.py`), while the "
        "augmenter was trained on OpenPose keypoints, whose knee and ankle sit elsewhere: a likely cause, not "
        "proven here.",
        "",
        f"IK residuals (mean per marker): reference {rows['reference']['ik_residuals_mm']['mean']} mm, anatomical "
        f"{ml['ik_residuals_mm']['mean']} mm, augmented {aug['ik_residuals_mm']['mean']} mm. Gait, right side "
        f"(reference / anatomical / augmented): cadence {_fmt(rows['reference'], 'right', 'cadence_steps_per_min')}"
        f" / {_fmt(ml, 'right', 'cadence_steps_per_min')} / {_fmt(aug, 'right', 'cadence_steps_per_min')} "
        f"steps/min, speed {_fmt(rows['reference'], 'right', 'speed_m_s')} / {_fmt(ml, 'right', 'speed_m_s')} / "
        f"{_fmt(aug, 'right', 'speed_m_s')} m/s, stance {_fmt(rows['reference'], 'right', 'stance_share_percent')} "
        f"/ {_fmt(ml, 'right', 'stance_share_percent')} / {_fmt(aug, 'right', 'stance_share_percent')} %.",
        "",
        f"Speed: IK of the anatomical-marker trial {ml['ik_ms_per_frame']:.2f} ms per frame, "
        f"**{ml['ik_ms_per_frame']:.2f} s per 1,000 frames** (InverseKinematicsTool.run() alone, 36 marker tasks, "
        f"on this shared, loaded machine); scaling + IK + report {stage_s:.1f} s. Scaling, IK and report files of the "
        f"same trial in a fresh process importing only the kinematics modules: {rows['command']['seconds']:.1f} s "
        f"wall, **peak resident memory {rows['command']['peak_mib']:.0f} MiB** (the stage's computation; the "
        f"whole benchmark process peaked at {peak_mib:.0f} MiB). ALGORITHMS.md §8 measured ≈ 2 ms per frame "
        "on a quiet machine; this figure was taken with the load average above on 2 cores shared by eight engineers.",
    ]
    if video:
        lines += ["", f"Real video: IK residual mean {video['ours']['ik_residuals_mm']['mean']} mm (ours), "
                  f"{video['peer']['ik_residuals_mm']['mean']} mm (peer's); gait report: "
                  f"{video['ours']['gait']['note'] or 'walking'}."]
    if "video_problem" in rows:
        lines += ["", f"Real video: not computed — {rows['video_problem']}."]
    text = "\n".join(lines)
    print(text)
    if record:
        record_section("kinematics", text)
    return rows


def _mean(coordinates: dict) -> float:
    return sum(coordinates[n]["rmse_deg"] for n in COORDINATES) / len(COORDINATES)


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
