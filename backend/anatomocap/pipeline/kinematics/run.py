"""Kinematics of one trial, end to end: static pose → scaled model → IK → summary and gait report → files.

Shared by the ``anatomocap kinematics`` command, the service's ``kinematics`` stage and the benchmark.

The summary document (``summary.json``, and ``GET /trials/{id}/kinematics``), ``anatomocap-kinematics``
version 1: ``marker_set``, ``model``, ``subject`` {height_m, mass_kg}, ``static`` (how the model was scaled:
``source`` static-trial | standing-window | dynamic-trial, ``description`` (a sentence), ``start_s``, ``end_s``,
``mean_speed_m_s``; for a static trial ``motion`` {marker, p95_mm}, how far its most moving required marker
strays from its median place; ``neutral``, the coordinates held at 0° while the MarkerPlacer solved the
static pose, null for the setup files' own tasks; ``solved_deg`` {coordinate: degrees}, hip, knee and ankle
flexion in that solved pose; ``measured_deg`` {coordinate: degrees or null}, the same joints measured from the
static frames' markers before any IK (``core.static_posture``; null for a marker set without the landmarks);
``pelvis_widths_mm`` {static, trial: {ASIS, PSIS: mm}}, the pelvis's marker widths in the static trial and the
trial (null without a static trial or the landmarks); ``limits`` {posture_deg {joint: degrees},
pelvis_mismatch_mm, min_duration_s}, what the warnings check those against; for dynamic-trial also
``frames_used``, ``segments`` {measurement: {scale, pairs}} and ``expected_error`` {mean_rmse_deg,
per_coordinate, source} or null), ``frames``,
``frame_rate``, ``coordinates`` {name: {range_deg [min, max], rmse_deg, bias_deg (null without a reference)}},
``mean_rmse_deg``, ``time_s`` [F], ``angles_deg`` {name: [F]}, ``ik_residuals_mm`` {per_marker: {name:
{mean, rms, max}}, mean, max}, ``ik_seconds``, ``ik_ms_per_frame``, ``simulated``, ``reference`` (what the
RMSE is against, or null) and ``gait`` (``anatomocap.core.gait`` and :func:`gait_report`: ``walking``,
``note``, ``events``, ``spatiotemporal`` {right, left}, ``curves`` {coordinate: {right, left: {mean_deg[101],
sd_deg[101], cycles}, ground_truth?: {right, left}}}), ``expected_error`` (:func:`expected_error`: the error
to expect of each angle, from the benchmark, for the method the markers were triangulated by, with its
source) and ``warnings`` (``core.kinematics.static_warnings``: a bent, moving or too short static pose, or a
static whose markers were placed apart from the trial's, named). Pelvis
translations are not in ``coordinates`` or ``angles_deg`` (they are in ``ik.mot``).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anatomocap.core import gait
from anatomocap.core.heading import find_heading, turned
from anatomocap.core.kinematics import (
    PRESETS,
    STATIC_NEUTRAL_JOINTS,
    JointAngles,
    KinematicsConfig,
    StaticPose,
    Subject,
    check_trial,
    coordinate_summary,
    mean_rmse_deg,
    static_pose_of,
    static_warnings,
    still_window,
    upright_frame,
)
from anatomocap.core.static_posture import pelvis_widths_mm, static_posture_deg
from anatomocap.core.trajectories import Trajectories
from anatomocap.io._files import atomic_path
from anatomocap.io.opensim_storage import install_file
from anatomocap.io.trc import write_trc
from anatomocap.pipeline.kinematics.marker_sets import (
    MODEL,
    WILD_TO_BODY25B,
    MarkerSetProfile,
    body25b_named,
    choose_profile,
    opencap_named,
    resource,
)
from anatomocap.pipeline.kinematics.opensim_tools import (
    SIDE_SUFFIX,
    InverseKinematics,
    inverse_kinematics,
    place_markers_per_side,
    scale_model,
    scale_model_from_trial,
    static_pose_deg,
)

SUMMARY_FORMAT = "anatomocap-kinematics"
#: Coordinates of the gait curves: name → (right, left) model coordinates (the simple model's knee and
#: ankle have one degree of freedom each, its subtalar joint one).
GAIT_COORDINATES = {
    "pelvis_tilt": ("pelvis_tilt", "pelvis_tilt"),
    "pelvis_list": ("pelvis_list", "pelvis_list"),
    "pelvis_rotation": ("pelvis_rotation", "pelvis_rotation"),
    "hip_flexion": ("hip_flexion_r", "hip_flexion_l"),
    "hip_adduction": ("hip_adduction_r", "hip_adduction_l"),
    "hip_rotation": ("hip_rotation_r", "hip_rotation_l"),
    "knee_angle": ("knee_angle_r", "knee_angle_l"),
    "ankle_angle": ("ankle_angle_r", "ankle_angle_l"),
    "subtalar_angle": ("subtalar_angle_r", "subtalar_angle_l"),
}

#: The expected error of scaling from the dynamic trial, per marker set (the angles of a SIMULATED walk
#: scaled from itself against the same walk scaled from its static trial: RMSE and mean offset per
#: coordinate, degrees), as ``python -m anatomocap.benchmarks.kinematics_scaling --record`` measured it.
DYNAMIC_SCALING_ERROR = ("anatomocap.pipeline.kinematics", "data/dynamic_scaling_error.json")


#: The expected error of the angles themselves, per triangulation method and marker set (SIMULATED video of real
#: marker-based recordings scaled from their static trials against marker-based IK of the same recordings: per
#: coordinate the larger RMSE of the recordings, its mean offset and the recording), as ``python -m
#: anatomocap.benchmarks.kinematics_error --record`` measured it: {``default_method``, ``methods`` {method:
#: {``source``, ``marker_sets`` {name: figures}}}}.
EXPECTED_ERROR = ("anatomocap.pipeline.kinematics", "data/expected_error.json")


def _recorded(data_file: tuple[str, str]) -> dict:
    """A benchmark's recorded error document."""
    return json.loads(resource(*data_file).read_text(encoding="utf-8"))


def dynamic_scaling_error(marker_set: str) -> dict | None:
    """{``mean_rmse_deg``, ``per_coordinate`` {name: {rmse_deg, bias_deg}}, ``source``} for ``marker_set``,
    or ``None`` where the benchmark did not measure it."""
    document = _recorded(DYNAMIC_SCALING_ERROR)
    measured = document["marker_sets"].get(marker_set)
    return None if measured is None else {**measured, "source": document["source"]}


def expected_error(marker_set: str, method: str | None) -> dict:
    """The summary's ``expected_error``: the error to expect of each angle of a ``marker_set`` trial whose
    markers were triangulated by ``method``.

    Args:
        method: the triangulation method, as the markers' metadata records it (``method``: written by
            ``core.reconstruction.reconstruct`` and the triangulate stage, kept by the augment stage);
            ``None`` where the markers do not say (a file of markers): the default method's figures, and the
            note says so.

    Returns:
        {``measured`` bool, ``mean_rmse_deg``, ``per_coordinate`` {name: {rmse_deg, bias_deg, recording}},
        ``source`` (which benchmark, which recordings, which method), ``method`` (the triangulation the figures
        were measured with), ``note``}; where the benchmark did not measure the marker set or the method,
        ``measured`` false, the figures null and ``note`` says so. The lab's own validation trials are not
        used: the service computes no marker-based joint angles of a validation trial yet.
    """
    document = _recorded(EXPECTED_ERROR)
    quoted = document["default_method"] if method is None else method
    recorded = document["methods"].get(quoted)
    if recorded is None:
        default = document["methods"][document["default_method"]]
        return {"measured": False, "mean_rmse_deg": None, "per_coordinate": {}, "source": default["source"],
                "method": quoted, "note": f"Not measured for {quoted} triangulation (the benchmark measured "
                                          f"{', '.join(sorted(document['methods']))}): no expected error can be given."}
    measured = recorded["marker_sets"].get(marker_set)
    if measured is None:
        return {"measured": False, "mean_rmse_deg": None, "per_coordinate": {}, "source": recorded["source"],
                "method": quoted,
                "note": f"Not measured for the {marker_set} marker set: no expected error can be given."}
    note = (f"Benchmark figures for markers triangulated from video by the {quoted} method (not for marker-based "
            "recordings), not this lab's: no validation trial of this lab gives marker-based joint angles to "
            "compare with.")
    if method is None:
        note += f" The markers do not record how they were triangulated: the default method's ({quoted}) figures."
    return {"measured": True, **measured, "source": recorded["source"], "method": quoted, "note": note}


#: Coordinates of the solved static pose in the summary (``static.solved_deg``).
_STATIC_REPORTED = tuple(f"{joint}_{side}" for joint in STATIC_NEUTRAL_JOINTS for side in "rl")


@dataclass(frozen=True)
class KinematicsResult:
    """What a kinematics run made: the summary document, IK's output, the scratch folder holding
    ``scaled.osim`` and the motion, and the markers IK solved ((F, K, 3) metres, Z up, turned to face the model's
    forward axis: ``summary["heading"]``)."""

    summary: dict
    ik: InverseKinematics
    model: Path
    work: Path
    markers: Trajectories


def gait_report(markers: Trajectories, profile: MarkerSetProfile, angles: JointAngles,
                config: KinematicsConfig, reference: JointAngles | None = None) -> dict:
    """Gait events, spatiotemporal parameters and cycle-normalised curves (with the reference's curves over
    the same cycles when given). A trial whose pelvis moves slower than ``config.walking_speed_m_s``, or
    whose gait markers are missing, is not a walk: ``walking`` false, with a ``note``."""
    empty = {"walking": False, "events": None, "spatiotemporal": None, "curves": {}}
    if any(n not in markers.names for n in profile.gait.names()):
        return {**empty, "note": "the gait markers are missing"}
    events = gait.gait_events(markers, profile.gait)
    if events.pelvis_speed_m_s < config.walking_speed_m_s:
        return {**empty, "note": f"not a walk: the pelvis moves at {events.pelvis_speed_m_s:.2f} m/s "
                                 f"(a walk is faster than {config.walking_speed_m_s} m/s)"}
    curves = {}
    ref_values = reference.at(angles.time_s) if reference is not None else None
    for label, pair in GAIT_COORDINATES.items():
        entry = {}
        for side, coordinate in zip(gait.SIDES, pair, strict=True):
            if coordinate not in angles.names:
                continue
            strikes = events.heel_strike_s[side]
            entry[side] = gait.curve_summary(gait.normalise_cycles(angles.time_s, angles.column(coordinate),
                                                                   strikes))
            if ref_values is not None and coordinate in reference.names:
                ref = ref_values[:, reference.names.index(coordinate)]
                entry.setdefault("ground_truth", {})[side] = gait.curve_summary(
                    gait.normalise_cycles(angles.time_s, ref, strikes))
        curves[label] = entry
    return {"walking": True, "note": None, "events": events.to_dict(),
            "spatiotemporal": gait.spatiotemporal(markers, profile.gait, events), "curves": curves}


def _residual_summary(residuals_mm: dict[str, np.ndarray]) -> dict:
    per_marker = {}
    for name, values in residuals_mm.items():
        values = values[np.isfinite(values)]
        if values.size:
            per_marker[name] = {"mean": round(float(values.mean()), 3),
                                "rms": round(float(np.sqrt(np.mean(values ** 2))), 3),
                                "max": round(float(values.max()), 3)}
    means = [v["mean"] for v in per_marker.values()]
    return {"per_marker": per_marker, "mean": round(float(np.mean(means)), 3) if means else None,
            "max": max((v["max"] for v in per_marker.values()), default=None)}


def _scaled_model(markers: Trajectories, static: Trajectories | None, profile: MarkerSetProfile, subject: Subject,
                  config: KinematicsConfig, work: Path, ik_workers: int) -> tuple[Path, dict]:
    """The scaled model and the summary's ``static`` member, from the first that exists of: the static trial
    (``static-trial``), the trial's still window (``standing-window``), the trial itself (``dynamic-trial``:
    ``opensim_tools.scale_model_from_trial``, with ``frames_used``, ``segments`` and ``expected_error``)."""
    if static is not None:
        source, pose = static, static_pose_of(static, profile.required, config, static_trial=True)
    else:
        source, pose = markers, still_window(markers, profile.required, config)
    if pose is not None:
        neutral = config.neutral_coordinates()
        model = scale_model(source, pose, profile, subject, work, neutral=neutral,
                            neutral_weight=config.static_neutral_weight)
        return model, {**pose.to_dict(), "neutral": None if neutral is None else list(neutral),
                       "solved_deg": static_pose_deg(work.resolve(), _STATIC_REPORTED),
                       "measured_deg": _measured_posture(source, pose, profile),
                       "pelvis_widths_mm": _pelvis_widths(markers, static, profile),
                       "limits": config.static_limits()}
    scaling = scale_model_from_trial(markers, profile, subject, work, config)
    document = {**scaling.lengths.pose.to_dict(), "frames_used": int(scaling.lengths.frames.max()),
                "segments": scaling.to_dict(), "placement": None,
                "expected_error": dynamic_scaling_error(profile.name)}
    if config.dynamic_placement:
        document["placement"] = _place_on_trial(markers, scaling.model, profile, subject, config, work, ik_workers)
        document["description"] += DYNAMIC_PLACEMENT_DESCRIPTION
    return scaling.model, document


def _measured_posture(markers: Trajectories, pose: StaticPose, profile: MarkerSetProfile) -> dict | None:
    """The summary's ``static.measured_deg``: the posture of ``pose``'s frames of ``markers`` measured from the
    markers (``core.static_posture``), or ``None`` for a marker set it cannot be measured with."""
    if profile.posture is None:
        return None
    inside = (markers.time_s >= pose.start_s - 1e-9) & (markers.time_s <= pose.end_s + 1e-9)
    frames = np.flatnonzero(inside)
    return static_posture_deg(markers.frames(int(frames[0]), int(frames[-1]) + 1), profile.posture)


def _pelvis_widths(markers: Trajectories, static: Trajectories | None, profile: MarkerSetProfile) -> dict | None:
    """The summary's ``static.pelvis_widths_mm``: {``static``, ``trial``: {ASIS, PSIS: mm}} of a static trial
    and the trial (``core.static_posture.pelvis_widths_mm``); ``None`` without a static trial or the landmarks."""
    if static is None or profile.posture is None:
        return None
    return {"static": pelvis_widths_mm(static, profile.posture), "trial": pelvis_widths_mm(markers, profile.posture)}


#: What the summary's ``static.description`` adds when the markers were placed on the dynamic trial.
DYNAMIC_PLACEMENT_DESCRIPTION = ("; the markers placed on each leg's most upright frames (the straightest knee "
                                 "while its foot is flat: mid-stance in a walk), that leg's hip, knee and ankle "
                                 "held at 0° there")


def _place_on_trial(markers: Trajectories, model: Path, profile: MarkerSetProfile, subject: Subject,
                    config: KinematicsConfig, work: Path, ik_workers: int) -> dict:
    """Place the markers of a model scaled from ``markers`` itself (``opensim_tools.place_markers_per_side``):
    IK with the markers at the generic places finds each side's knee angle (solved at
    ``config.dynamic_search_rate_hz`` and interpolated to every frame), ``core.kinematics.upright_frame``
    that side's most upright frame, and the MarkerPlacer holds that side's ``config.static_neutral`` joints
    at ``config.dynamic_neutral_deg`` over a ``config.dynamic_window_frames`` window around it.

    Returns:
        The summary's ``static.placement``: {right, left: {frame, start_s, end_s, held_deg, solved_deg}}.
    """
    step = max(1, int(markers.frame_rate // config.dynamic_search_rate_hz))
    unplaced = inverse_kinematics(markers.frames(0, markers.n_frames, step), model, profile, work, name="unplaced",
                                  workers=ik_workers).angles
    values = dict(config.dynamic_neutral_deg)
    half = config.dynamic_window_frames // 2
    windows, held, frames = {}, {}, {}
    for side, suffix in SIDE_SUFFIX.items():
        foot = markers.select([profile.gait.heel[side], profile.gait.toe[side]], allow_missing=True).points
        speed = np.linalg.norm(np.gradient(foot, axis=0), axis=-1).mean(axis=1) * markers.frame_rate
        knee = np.interp(markers.time_s, unplaced.time_s, unplaced.column(f"knee_angle{suffix}"))
        frame = upright_frame(knee, speed, config.dynamic_still_foot_share, config.dynamic_window_frames)
        first, last = max(frame - half, 0), min(frame + half, markers.n_frames - 1)
        frames[side] = frame
        windows[side] = (float(markers.time_s[first]), float(markers.time_s[last]))
        held[side] = {f"{joint}{suffix}": values.get(joint, 0.0) for joint in config.static_neutral or ()}
    place_markers_per_side(markers, model, profile, subject, work, windows, held, config.static_neutral_weight)
    return {side: {"frame": frames[side], "start_s": round(windows[side][0], 6), "end_s": round(windows[side][1], 6),
                   "held_deg": held[side],
                   "solved_deg": static_pose_deg(work.resolve(), list(held[side]), f"static_pose_{side}.mot")}
            for side in SIDE_SUFFIX}


def run_kinematics(markers: Trajectories, subject: Subject, *, work: Path, static: Trajectories | None = None,
                   marker_set: str = "auto", config: KinematicsConfig = PRESETS["default"],
                   reference: JointAngles | None = None, reference_label: str | None = None,
                   ik_workers: int = 1) -> KinematicsResult:
    """Scale the model from the static pose, run IK on ``markers`` and summarise.

    Wild keypoints (COCO-WholeBody names) are renamed to the BODY_25B set's names first, and augmented
    markers back to OpenCap's names for the ``lstm`` set. Each trial is then turned about the vertical to face
    the model's forward axis (``core.heading``: the walk by its pelvis's travel, a static trial by its facing,
    a walk there and back not at all; ``heading`` and ``static.heading`` in the summary), so that the pelvis
    angles are relative to the direction of progression (``pelvis_tilt`` sagittal, ``pelvis_list`` obliquity,
    ``pelvis_rotation`` ≈ 0 walking straight); the gait report is computed from the markers as given.

    Args:
        markers: the dynamic trial, (F, K, 3) metres, Z up.
        subject: height and mass (from the subject record, or the command line).
        work: an existing scratch folder for OpenSim's files (the caller removes it).
        static: a static trial; without one, the stillest window of ``markers``, and without a still window
            ``markers`` themselves (:func:`_scaled_model`; ``static.source`` says which).
        marker_set: ``auto`` or a key of ``marker_sets.PROFILES``.
        reference: joint angles to compare with (e.g. IK of marker-based ground truth): ``rmse_deg``.
        ik_workers: processes solving IK's chunks at once (``opensim_tools.inverse_kinematics``); the default,
            1, is one serial solve: chunks differ from it by up to ≈ 1° in some frames (OpenSim's solution
            depends on the pose it starts from; docs/benchmarks.md, whole trial).

    Raises:
        MissingMarkers, InvalidTrajectories: a trial lacks required markers or has too few frames.
        NoStaticPose: a static trial never complete, or a trial too short or too incomplete to scale from.
        KinematicsFailed: OpenSim failed.
    """
    if WILD_TO_BODY25B.keys() & set(markers.names):
        markers = body25b_named(markers)
        static = body25b_named(static) if static is not None else None
    profile = choose_profile(markers.names, marker_set)
    if profile.name == "lstm":
        markers = opencap_named(markers)
        static = opencap_named(static) if static is not None else None
    check_trial(markers, profile.required, config, "trial")
    if static is not None:
        check_trial(static, profile.required, KinematicsConfig(min_frames=2), "static trial")
    world = markers
    heading = find_heading(markers, profile.gait.pelvis)
    markers = turned(markers, heading.rotation_deg)
    static_heading = None
    if static is not None:
        static_heading = find_heading(static, profile.gait.pelvis)
        static = turned(static, static_heading.rotation_deg)
    model, static_document = _scaled_model(markers, static, profile, subject, config, work, ik_workers)
    if static_heading is not None:
        static_document = {**static_document, "heading": static_heading.to_dict()}
    ik = inverse_kinematics(markers, model, profile, work, workers=ik_workers)
    angles = ik.angles
    coordinates = coordinate_summary(angles, reference)
    rotations = angles.rotations
    summary = {
        "format": SUMMARY_FORMAT,
        "version": 1,
        "marker_set": profile.name,
        "model": Path(MODEL[1]).name,
        "subject": {"height_m": subject.height_m, "mass_kg": subject.mass_kg},
        "static": static_document,
        "heading": heading.to_dict(),
        "frames": int(len(angles.time_s)),
        "frame_rate": markers.frame_rate,
        "coordinates": coordinates,
        "mean_rmse_deg": mean_rmse_deg(coordinates),
        "reference": reference_label if reference is not None else None,
        "time_s": [round(float(t), 6) for t in angles.time_s],
        "angles_deg": {name: [round(float(v), 4) for v in angles.column(name)] for name in rotations},
        "ik_residuals_mm": _residual_summary(ik.residuals_mm),
        "ik_seconds": round(ik.seconds, 4),
        "ik_ms_per_frame": round(ik.seconds / max(len(angles.time_s), 1) * 1e3, 4),
        "simulated": bool(markers.metadata.get("simulated", False)),
        "gait": gait_report(world, profile, angles, config, reference),
        "expected_error": expected_error(profile.name, markers.metadata.get("method")),
        "warnings": static_warnings(static_document, config),
    }
    return KinematicsResult(summary, ik, model, work, markers)


def json_text(document: dict) -> str:
    return json.dumps(document, indent=1, allow_nan=False) + "\n"


def write_kinematics(result: KinematicsResult, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``ik.mot``, ``ik.trc`` (the markers IK solved, in OpenSim's Y-up axes as IK read them: turned to
    face the model's forward axis), ``scaled.osim``, ``summary.json``, ``gait.json`` (the summary's ``gait``
    with its ``expected_error`` and ``warnings``) and ``plots/*.png`` into ``out_dir``, each atomically;
    returns {kind: path}."""
    from anatomocap.io.kinematics_plots import write_kinematics_plots

    out = Path(out_dir)
    paths = {"ik_mot": out / "ik.mot", "ik_trc": out / "ik.trc", "scaled_osim": out / "scaled.osim",
             "summary": out / "summary.json", "gait": out / "gait.json"}
    install_file(result.ik.motion, paths["ik_mot"])
    write_trc(result.markers, paths["ik_trc"], y_up=True)
    install_file(result.model, paths["scaled_osim"])
    gait_document = {**result.summary["gait"], "expected_error": result.summary["expected_error"],
                     "warnings": result.summary["warnings"]}
    for kind, document in (("summary", result.summary), ("gait", gait_document)):
        with atomic_path(paths[kind]) as tmp:
            tmp.write_text(json_text(document), encoding="utf-8")
    paths.update(write_kinematics_plots(result.summary, out / "plots"))
    return paths


def reference_from_markers(ground_truth: Trajectories, subject: Subject, *, work: Path,
                           static: Trajectories | None = None, config: KinematicsConfig = PRESETS["default"]
                           ) -> tuple[JointAngles, dict]:
    """IK of marker-based ground truth (RRIS40 names) with the same model, marker set and tools: the
    reference of markerless kinematics. Returns the angles and the reference's summary."""
    result = run_kinematics(ground_truth, subject, static=static, marker_set="rris40", config=config, work=work)
    return result.ik.angles, result.summary


def _read_markers_file(path: Path, *, y_up: bool) -> Trajectories:
    from anatomocap.io.ground_truth import READERS, read_ground_truth
    from anatomocap.io.markers import read_markers
    from anatomocap.io.trc import read_trc

    if path.suffix.lower() == ".trc":
        return read_trc(path, y_up=y_up)
    if path.suffix.lower() == ".tsv" and path.suffix.lower() in READERS:
        return read_ground_truth(path)
    return read_markers(path)


def kinematics_files(markers_path: Path, out_dir: Path, subject: Subject, *, static_path: Path | None = None,
                     ground_truth: Path | None = None, ground_truth_static: Path | None = None,
                     marker_set: str = "auto", y_up: bool = False) -> dict[str, Path]:
    """``anatomocap kinematics`` on files: everything is computed in a scratch folder first, then written.

    Args:
        markers_path: the trial's markers (TRC, C3D, CSV; Qualisys TSV as ground truth is read too).
        static_path: the static trial; without it the trial's stillest window is used.
        ground_truth: reference joint angles: a ``.mot``, or marker-based markers (TRC/C3D/TSV, RRIS40 names
            after ``read_ground_truth``'s mapping) that go through the same scaling and IK, scaled from
            ``ground_truth_static`` (else their own standing window).
        y_up: TRC inputs are in OpenSim's Y-up axes (as Pose2Sim writes them).
    """
    from anatomocap.io.ground_truth import read_ground_truth
    from anatomocap.io.opensim_storage import read_mot

    markers = _read_markers_file(markers_path, y_up=y_up)
    static = _read_markers_file(static_path, y_up=y_up) if static_path is not None else None
    with tempfile.TemporaryDirectory(prefix="anatomocap-kinematics-") as scratch:
        reference, label = None, None
        if ground_truth is not None:
            label = str(ground_truth)
            if ground_truth.suffix.lower() == ".mot":
                reference = read_mot(ground_truth)
            else:
                truth_static = read_ground_truth(ground_truth_static) if ground_truth_static else None
                (Path(scratch) / "reference").mkdir()
                reference, _ = reference_from_markers(read_ground_truth(ground_truth), subject,
                                                      static=truth_static, work=Path(scratch) / "reference")
        (Path(scratch) / "trial").mkdir()
        result = run_kinematics(markers, subject, static=static, marker_set=marker_set, reference=reference,
                                reference_label=label, work=Path(scratch) / "trial")
        return write_kinematics(result, out_dir)
