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

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, seeded_main, today
from anatomocap.core.errors import AnatomocapError
from anatomocap.core.kinematics import PRESETS, STATIC_NEUTRAL_JOINTS, KinematicsConfig, Subject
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


def _markerless(source: Path, seed: int, method: str) -> tuple[Trajectories, Trajectories]:
    """(triangulation by ``method``, ground truth at the video frames) of a simulated scene of ``source``."""
    scene = simulate_scene_from(source, seed=seed)
    markers = reconstruct(scene.rig, scene.detections, method).markers
    truth = scene.ground_truth
    return (Trajectories(markers.points, markers.names, markers.frame_rate, truth.time_s,
                         {**markers.metadata, "simulated": True}), truth)


def _augmented(source: Path, seed: int, method: str) -> Trajectories:
    """OpenCap's augmenter on the triangulation (by ``method``) of simulated wild-keypoint detections of
    ``source`` (``core/synthetic/wild_keypoints.py``), on the recording's clock."""
    from anatomocap.core.synthetic.corruption import CorruptionModel
    from anatomocap.core.synthetic.wild_keypoints import simulate_wild_scene
    from anatomocap.pipeline.augment import augment_trajectories
    from anatomocap.pipeline.simulate import source_trajectories

    wild = simulate_wild_scene(source_trajectories(source), None, CorruptionModel.preset("default"), seed)
    keypoints = reconstruct(wild.scene.rig, wild.scene.detections, method).markers
    keypoints = Trajectories(keypoints.points, keypoints.names, keypoints.frame_rate, wild.anatomical.time_s,
                             {**keypoints.metadata, "simulated": True})
    started = time.perf_counter()
    augmented = augment_trajectories(keypoints, SUBJECT.height_m, SUBJECT.mass_kg).augmented.markers
    return Trajectories(augmented.points, augmented.names, augmented.frame_rate, augmented.time_s,
                        {**augmented.metadata, "augment_seconds": time.perf_counter() - started})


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


def _scene(trial: Path, static_trial: Path, seed: int, augmented: bool,
           method: str = "strategic") -> dict[str, Trajectories]:
    """The SIMULATED inputs of one recording with its static trial, triangulated by ``method``: ground truth
    and anatomical markers of both, and with ``augmented`` the augmenter's markers of both (the walk's
    metadata ``augment_seconds``: the augmenter's time on it)."""
    walk, walk_truth = _markerless(trial, seed, method)
    static, static_truth = _markerless(static_trial, seed, method)
    scene = {"walk": walk, "walk_truth": walk_truth, "static": static, "static_truth": static_truth}
    if augmented:
        scene["aug_walk"] = _augmented(trial, seed, method)
        scene["aug_static"] = _augmented(static_trial, seed, method)
    return scene


def _compare(scene: dict[str, Trajectories], config: KinematicsConfig, work: Path, label: str,
             paths: tuple[str, ...] = ("anatomical", "augmented")) -> dict:
    """Reference IK of the ground truth and IK of each markerless path, all with ``config``: the summaries."""
    work.mkdir(parents=True)
    (work / "ref").mkdir()
    reference, ref_summary = reference_from_markers(scene["walk_truth"], SUBJECT, static=scene["static_truth"],
                                                    config=config, work=work / "ref")
    out = {"reference": ref_summary}
    for path in paths:
        (work / path).mkdir()
        walk, static, marker_set = ((scene["walk"], scene["static"], "rris40") if path == "anatomical" else
                                    (scene["aug_walk"], scene["aug_static"], "lstm"))
        out[path] = run_kinematics(walk, SUBJECT, static=static, marker_set=marker_set, config=config,
                                   reference=reference, reference_label=label, work=work / path).summary
    return out


#: Which joints the static pose holds at 0° (``KinematicsConfig.static_neutral``): the controlled experiment.
VARIANTS = {"setup files' own tasks (before)": None, "none held": (), "knee, ankle": ("knee_angle", "ankle_angle"),
            "hip flexion, knee, ankle (after, default)": STATIC_NEUTRAL_JOINTS}


def run(seed: int = 0, record: bool = False) -> dict:
    data = shared_data_dir()
    mocap = data / "mocap"
    after, before = PRESETS["default"], PRESETS["setup-files"]
    rows: dict = {}
    with tempfile.TemporaryDirectory() as scratch:
        work = Path(scratch)
        rris = _scene(mocap / "rris-walking.tsv", mocap / "rris-static.tsv", seed, augmented=True)
        bio = _scene(mocap / "biobuddy-right-hip.c3d", mocap / "biobuddy-static.c3d", seed, augmented=True)
        started = time.perf_counter()
        rows["after"] = _compare(rris, after, work / "after", "IK of rris-walking.tsv markers")
        stage_s = time.perf_counter() - started
        rows["before"] = _compare(rris, before, work / "before", "IK of rris-walking.tsv markers")
        rows["bio_after"] = _compare(bio, after, work / "bio_after", "IK of biobuddy-right-hip.c3d markers")
        rows["bio_before"] = _compare(bio, before, work / "bio_before", "IK of biobuddy-right-hip.c3d markers")
        rows["variants"] = {}
        for i, (name, joints) in enumerate(VARIANTS.items()):
            if joints == after.static_neutral:
                rows["variants"][name] = rows["after"]
            elif joints is None:
                rows["variants"][name] = rows["before"]
            else:
                rows["variants"][name] = _compare(rris, KinematicsConfig(static_neutral=joints),
                                                  work / f"variant{i}", "IK of rris-walking.tsv markers")
        rows["command"] = _fresh_process_peak(rris["walk"], rris["static"], work / "command")
        (work / "video").mkdir()
        try:
            rows["video"] = _video_agreement(data, work / "video")
        except AnatomocapError as exc:
            rows["video_problem"] = f"{exc.type}: {exc.detail}"
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    text = "\n".join(_report(rows, seed, stage_s, peak_mib))
    print(text)
    if record:
        record_section("kinematics", text)
    return rows


def _cell(summary: dict, name: str) -> str:
    entry = summary["coordinates"][name]
    return f"{entry['rmse_deg']:.2f} / {entry['bias_deg']:+.2f}"


def _max_bias(summary: dict) -> float:
    return max(abs(summary["coordinates"][n]["bias_deg"]) for n in COORDINATES)


def _static(summary: dict, name: str) -> str:
    value = summary["static"]["solved_deg"].get(name)
    return "n/a" if value is None else f"{value:.1f}"


def _report(rows: dict, seed: int, stage_s: float, peak_mib: float) -> list[str]:
    after, before, bio, bio_before = rows["after"], rows["before"], rows["bio_after"], rows["bio_before"]
    video = rows.get("video")
    columns = [("RRIS walk, anatomical", before, after, "anatomical"),
               ("RRIS walk, augmented", before, after, "augmented"),
               ("biobuddy, anatomical", bio_before, bio, "anatomical"),
               ("biobuddy, augmented", bio_before, bio, "augmented")]
    header = "| coordinate | " + " | ".join(f"{label}: before | after" for label, *_ in columns)
    table = [header + " | RRIS reference range (°) | real video, ours vs peer: RMSE |",
             "|---|" + "---|---|" * len(columns) + "---|---|"]
    for name in COORDINATES:
        lo, hi = after["reference"]["coordinates"][name]["range_deg"]
        agree = video["agreement"][name]["rmse_deg"] if video else None
        cells = " | ".join(f"{_cell(b[path], name)} | {_cell(a[path], name)}" for _, b, a, path in columns)
        table.append(f"| {name} | {cells} | {lo:.1f} … {hi:.1f} | {'n/a' if agree is None else f'{agree:.2f}'} |")
    means = " | ".join(f"**{_mean(b[path]['coordinates']):.2f}** | **{_mean(a[path]['coordinates']):.2f}**"
                       for _, b, a, path in columns)
    video_mean = f"**{_mean(video['agreement']):.2f}**" if video else "n/a"
    table.append(f"| **mean RMSE** | {means} | | {video_mean} |")
    table.append("| **largest \\|bias\\|** | " + " | ".join(
        f"{_max_bias(b[path]):.2f} | {_max_bias(a[path]):.2f}" for _, b, a, path in columns) + " | | |")
    variants = ["| static pose holds at 0° | augmented: mean RMSE (°) | largest \\|bias\\| (°) "
                "| knee bias R / L (°) | hip flexion bias R / L (°) | static solved, augmented: hip / knee / ankle R "
                "(°) | static solved, reference: hip / knee / ankle R (°) | anatomical: mean RMSE (°) |",
                "|---|---|---|---|---|---|---|---|"]
    for name, result in rows["variants"].items():
        aug, ref = result["augmented"], result["reference"]
        bias = aug["coordinates"]
        variants.append(
            f"| {name} | {_mean(bias):.2f} | {_max_bias(aug):.2f} | {bias['knee_angle_r']['bias_deg']:+.2f} / "
            f"{bias['knee_angle_l']['bias_deg']:+.2f} | {bias['hip_flexion_r']['bias_deg']:+.2f} / "
            f"{bias['hip_flexion_l']['bias_deg']:+.2f} | "
            + " / ".join(_static(aug, f"{j}_r") for j in STATIC_NEUTRAL_JOINTS) + " | "
            + " / ".join(_static(ref, f"{j}_r") for j in STATIC_NEUTRAL_JOINTS)
            + f" | {_mean(result['anatomical']['coordinates']):.2f} |")
    ml, ref = after["anatomical"], after["reference"]
    aug = after["augmented"]
    lines = [
        "## Kinematics: markerless against marker-based IK",
        "",
        f"`python -m anatomocap.benchmarks.kinematics --seed {seed} --record` on {today()}, {machine_description()},"
        f" load average {os.getloadavg()[0]:.1f}. Model_Pose2Sim_simple.osim and OpenSim 4.6 ScaleTool + "
        "MarkerPlacer + InverseKinematicsTool throughout, the same configuration for the reference and the "
        "markerless paths. Reference: IK of the recording's own markers (RRIS40 set) at the simulated video "
        f"frames ({ml['frames']} at 50 fps for RRIS), scaled from its static trial (`rris-static.tsv`, "
        "`biobuddy-static.c3d`). Anatomical markers: strategic triangulation of SIMULATED anatomical "
        f"detections (8-camera ring, default corruption, seed {seed}) of both trials, RRIS40 set. Augmented: "
        "SIMULATED wild-keypoint detections of both trials (`core/synthetic/wild_keypoints.py`), strategic "
        "triangulation, OpenCap's LSTM augmenter v0.3, OpenCap's `Markers_LSTM.xml` set. Cells: RMSE / mean "
        "offset (bias, markerless − reference), degrees, over all frames, no offset removed. **before**: the "
        "`setup-files` preset, the previous default (each setup file's own MarkerPlacer coordinate tasks: the "
        "wheel's LSTM setup leaves hips and knees free, the RRIS40 setup holds knees and ankles); **after**: the "
        "default, the static pose held at the anatomical neutral (hip flexion, knee, ankle at 0°, weight 0.1, "
        "as OpenCap's scaling setup) and the lumbar flexion held as the IK setup holds it (0°, weight 0.1) for "
        "every marker set (`docs/kinematics-static-pose.md`). Real video: the "
        "pose2sim demo trial (real, 4 cameras, 100 frames at 60 fps), our strategic triangulation of the "
        "peer's own 2D BODY_25B keypoints against the peer's triangulation, both scaled from the whole trial "
        "(the subject never stands still) and solved with the wheel's BODY_25B set: agreement, not accuracy. "
        "Not measured: `bmc-walk1.trc` (a walk without a static trial or a standing window) and "
        "`pig-stairs-movement.c3d` (Plug-in Gait lacks the medial knee, ankle and 5th metatarsal markers the "
        "RRIS40 set needs).",
        "",
        *table,
        "",
        "Which joints the static pose holds (RRIS walk, the same choice for reference and markerless; "
        "`KinematicsConfig.static_neutral`). The static solved: the MarkerPlacer's solution of the static trial "
        "(`static.solved_deg`), which becomes the zero of every later angle:",
        "",
        *variants,
        "",
        "Published anchors (mean error against marker-based IK, ALGORITHMS.md §8): video keypoints without "
        "augmentation 9.6°, OpenCap's original augmenter 5.3°, the 2024 marker enhancer 4.1°. Our figures come "
        "from simulated detections of real motion and are not comparable one to one: the simulated detector "
        "errs by the documented corruption model only (no soft-tissue or clothing effects, the camera model is "
        "exact).",
        "",
        f"IK residuals (mean per marker, after): reference {ref['ik_residuals_mm']['mean']} mm, anatomical "
        f"{ml['ik_residuals_mm']['mean']} mm, augmented {aug['ik_residuals_mm']['mean']} mm. Gait, right side "
        f"(reference / anatomical / augmented): cadence {_fmt(ref, 'right', 'cadence_steps_per_min')}"
        f" / {_fmt(ml, 'right', 'cadence_steps_per_min')} / {_fmt(aug, 'right', 'cadence_steps_per_min')} "
        f"steps/min, speed {_fmt(ref, 'right', 'speed_m_s')} / {_fmt(ml, 'right', 'speed_m_s')} / "
        f"{_fmt(aug, 'right', 'speed_m_s')} m/s, stance {_fmt(ref, 'right', 'stance_share_percent')} "
        f"/ {_fmt(ml, 'right', 'stance_share_percent')} / {_fmt(aug, 'right', 'stance_share_percent')} %.",
        "",
        f"Speed: IK of the anatomical-marker trial {ml['ik_ms_per_frame']:.2f} ms per frame, "
        f"**{ml['ik_ms_per_frame']:.2f} s per 1,000 frames** (InverseKinematicsTool.run() alone, 36 marker tasks, "
        f"on this shared, loaded machine); reference + anatomical + augmented scaling, IK and report {stage_s:.1f} s. "
        "Scaling, IK and report files of the same trial in a fresh process importing only the kinematics modules: "
        f"{rows['command']['seconds']:.1f} s wall, **peak resident memory {rows['command']['peak_mib']:.0f} MiB** "
        f"(the stage's computation; the whole benchmark process peaked at {peak_mib:.0f} MiB). ALGORITHMS.md §8 "
        "measured ≈ 2 ms per frame on a quiet machine; this figure was taken with the load average above on 2 "
        "cores shared with other engineers.",
    ]
    if video:
        lines += ["", f"Real video: IK residual mean {video['ours']['ik_residuals_mm']['mean']} mm (ours), "
                  f"{video['peer']['ik_residuals_mm']['mean']} mm (peer's); gait report: "
                  f"{video['ours']['gait']['note'] or 'walking'}."]
    if "video_problem" in rows:
        lines += ["", f"Real video: not computed — {rows['video_problem']}."]
    return lines


def _mean(coordinates: dict) -> float:
    return sum(coordinates[n]["rmse_deg"] for n in COORDINATES) / len(COORDINATES)


def _fmt(summary: dict, side: str, key: str) -> str:
    values = (summary["gait"].get("spatiotemporal") or {}).get(side) or {}
    stats = values.get(key)
    return f"{stats['mean']:.2f}" if stats else "n/a"


def main() -> None:
    seeded_main(__doc__.splitlines()[0], run)


if __name__ == "__main__":
    main()
