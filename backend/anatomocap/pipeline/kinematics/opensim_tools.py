"""Driving OpenSim's ScaleTool (with its MarkerPlacer) and InverseKinematicsTool in a scratch folder.

OpenSim quirks handled here (ALGORITHMS.md §8): ScaleTool and its MarkerPlacer prepend the setup file's
folder to absolute marker-file and output paths, so every file lives in the scratch folder and is named
relative to it, the setup being written there and loaded from there by its absolute path (a relative
setup path gets its folder prepended twice); IK's model file, by contrast, is resolved against the working
directory, so it is given absolute; ``ScaleTool.run()`` can return False
though it wrote its files, and True without them, so success is judged by the files, and any failure is a
``KinematicsFailed`` naming the step. OpenSim's log goes to no file (it would write ``opensim.log`` into the
working directory) and only its warnings are printed.

Markers go to OpenSim as TRC in millimetres in its Y-up frame (``write_trc(..., y_up=True)``:
TRC (X, Y, Z) = world (Y, Z, X) of the project's Z-up world).
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anatomocap.core.errors import KinematicsFailed
from anatomocap.core.kinematics import (
    JointAngles,
    KinematicsConfig,
    SegmentLengths,
    StaticPose,
    Subject,
    dynamic_segment_lengths,
)
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.opensim_storage import join_storage_rows, read_mot, read_storage
from anatomocap.io.trc import Y_UP_AXES, write_trc
from anatomocap.pipeline.kinematics.marker_sets import MODEL, MarkerSetProfile, resource

GENERIC_MODEL = "generic.osim"
MARKER_SET = "markers.xml"
SCALED_MODEL = "scaled.osim"
MOTION = "ik.mot"
#: The MarkerPlacer's solved static pose (OpenSim states: radians, ``/jointset/<joint>/<coordinate>/value``).
STATIC_POSE = "static_pose.mot"
#: The wheel's bone meshes (only for viewing; without them OpenSim warns for every mesh).
GEOMETRY = ("Pose2Sim", "OpenSim_Setup/Geometry")


def _opensim():
    import opensim

    opensim.Logger.removeFileSink()
    opensim.Logger.setLevelString("warn")
    opensim.ModelVisualizer.addDirToGeometrySearchPaths(str(resource(*GEOMETRY)))
    return opensim


def _copy_resource(pair: tuple[str, str], target: Path) -> Path:
    with resource(*pair).open("rb") as src, open(target, "wb") as dst:
        shutil.copyfileobj(src, dst)
    return target


def _time_range(opensim, start_s: float, end_s: float):
    values = opensim.ArrayDouble()
    values.append(float(start_s))
    values.append(float(end_s))
    return values


def _run(step: str, action) -> bool:
    try:
        return bool(action())
    except RuntimeError as exc:
        raise KinematicsFailed(f"OpenSim {step} failed: {exc}", step=step) from exc


def _check_output(step: str, path: Path) -> None:
    if not path.is_file() or path.stat().st_size == 0:
        raise KinematicsFailed(f"OpenSim {step} did not write {path.name}", step=step, file=path.name)


def _scale_tool(opensim, profile: MarkerSetProfile, subject: Subject, work: Path):
    """The profile's ScaleTool with the subject's mass and height and the generic model and marker set copied
    into ``work`` (the setup shared by both ways of scaling)."""
    _copy_resource(MODEL, work / GENERIC_MODEL)
    _copy_resource(profile.markers, work / MARKER_SET)
    _copy_resource(profile.scaling_setup, work / "scale_generic.xml")
    tool = opensim.ScaleTool(str(work / "scale_generic.xml"))
    tool.setSubjectMass(subject.mass_kg)
    tool.setSubjectHeight(subject.height_m * 1000.0)
    maker = tool.getGenericModelMaker()
    maker.setModelFileName(GENERIC_MODEL)
    maker.setMarkerSetFileName(MARKER_SET)
    return tool


def _run_scale_tool(opensim, tool, work: Path) -> Path:
    tool.printToXML(str(work / "scale_setup.xml"))
    _run("scaling", lambda: opensim.ScaleTool(str(work / "scale_setup.xml")).run())
    _check_output("scaling", work / SCALED_MODEL)
    return work / SCALED_MODEL


def _ik_coordinate_tasks(opensim, profile: MarkerSetProfile, work: Path) -> list:
    """The coordinate tasks the profile's IK setup applies to every trial frame (copies; the wheel's and the
    RRIS40 IK setups hold ``L5_S1_Flex_Ext`` at the model's default, 0, with weight 0.1)."""
    setup = _copy_resource(profile.ik_setup, work / "ik_tasks.xml")
    tool = opensim.InverseKinematicsTool(str(setup))   # kept: its task set is a view
    tasks = tool.getIKTaskSet()
    return [tasks.get(i).clone() for i in range(tasks.getSize())
            if opensim.IKCoordinateTask.safeDownCast(tasks.get(i)) is not None and tasks.get(i).getApply()]


def _hold_neutral(opensim, placer, neutral: Mapping[str, float], weight: float, also: Sequence = ()) -> None:
    """Replace the MarkerPlacer's coordinate tasks by ``neutral`` {coordinate: degrees} held with ``weight``,
    and the tasks ``also`` (:func:`_ik_coordinate_tasks`) for the coordinates ``neutral`` does not name.

    The MarkerPlacer solves one IK frame of the static pose with its tasks, then moves the markers onto the
    measured ones in that pose, so the pose it finds becomes the zero of every later IK (ALGORITHMS.md §9).
    Without a task a joint takes whatever the unplaced markers give: for OpenCap's augmented markers on the
    wheel's ``Markers_LSTM.xml`` places that is a crouch (28° / 23° of knee flexion on RRIS's standing trial),
    which every later angle then carries as an offset. The same tasks serve every marker set, so markerless
    and marker-based kinematics define their zero alike.

    A static trial's placement (:func:`scale_model`) passes the IK setup's own tasks as ``also`` (lumbar
    flexion held at 0, weight 0.1, in every setup; OpenCap's scaling setup holds its lumbar extension at 0 with 0.1
    too, ALGORITHMS.md §9), so that the static is solved with the priors of every trial frame: left free,
    RRIS's static solved at −4.4° of lumbar flexion, its torso markers were placed for that pose, and IK,
    pulling the lumbar joint back to 0, tilted the pelvis under them (the reference's pelvis 5.3° off its own
    pelvis markers, ASIS residuals 28 mm; the video path's hip flexion offset −3.0° / −2.2°;
    docs/kinematics-static-pose.md, "The hip offset"). The per-leg placement on a dynamic trial
    (:func:`place_markers_per_side`) does not: there the anatomical markers' angles scaled from RRIS's walk
    read 7.29° against marker-based IK with them, 3.99° without (hip flexion −15°; 2026-12-25).
    """
    tasks = placer.getIKTaskSet()
    for i in range(tasks.getSize()):
        if opensim.IKCoordinateTask.safeDownCast(tasks.get(i)) is not None:
            tasks.get(i).setApply(False)
    held = []
    for name, degrees in neutral.items():
        task = opensim.IKCoordinateTask()
        task.setName(name)
        task.setApply(True)
        task.setWeight(weight)
        task.setValueType(opensim.IKCoordinateTask.ManualValue)
        task.setValue(float(np.radians(degrees)))
        held.append(task)
    held += [task for task in also if task.getName() not in neutral]
    for task in held:
        index = tasks.getIndex(task.getName())
        if index >= 0:
            tasks.remove(index)
        tasks.cloneAndAppend(task)


def scale_model(static: Trajectories, pose: StaticPose, profile: MarkerSetProfile, subject: Subject,
                work: Path, *, neutral: Sequence[str] | None, neutral_weight: float) -> Path:
    """Scale the generic model to the static pose and place its markers (ScaleTool + MarkerPlacer).

    Args:
        static: (F, K, 3) metres, Z up; the frames of ``pose`` are used (their mean, as ScaleTool does).
        work: an empty scratch folder; ``scaled.osim`` is written there.
        neutral: model coordinates held at 0 rad in the static pose (``KinematicsConfig.neutral_coordinates``),
            the setup file's own coordinate tasks switched off and the IK setup's applied
            (:func:`_hold_neutral`); ``None`` keeps the setup file's tasks.
        neutral_weight: their tasks' weight.

    Returns:
        The scaled model with its placed markers (those present in the static trial).

    Raises:
        KinematicsFailed: OpenSim raised or did not write the scaled model.
    """
    opensim = _opensim()
    work = work.resolve()
    write_trc(static, work / "static.trc", y_up=True)
    tool = _scale_tool(opensim, profile, subject, work)
    window = _time_range(opensim, pose.start_s, pose.end_s)
    scaler = tool.getModelScaler()
    scaler.setApply(True)
    scaler.setMarkerFileName("static.trc")
    scaler.setTimeRange(window)
    scaler.setOutputModelFileName("")
    scaler.setOutputScaleFileName("")
    placer = tool.getMarkerPlacer()
    placer.setApply(True)
    placer.setMarkerFileName("static.trc")
    placer.setTimeRange(window)
    placer.setOutputModelFileName(SCALED_MODEL)
    placer.setOutputMotionFileName(STATIC_POSE)
    placer.setOutputMarkerFileName("")
    if neutral is not None:
        _hold_neutral(opensim, placer, dict.fromkeys(neutral, 0.0), neutral_weight,
                      _ik_coordinate_tasks(opensim, profile, work))
    return _run_scale_tool(opensim, tool, work)


@dataclass(frozen=True)
class DynamicScaling:
    """A model scaled from a dynamic trial (:func:`scale_model_from_trial`).

    Attributes:
        model: ``scaled.osim`` in the scratch folder.
        lengths: the trial's marker distances (``core.kinematics.dynamic_segment_lengths``).
        model_length_m: {pair: the generic model's distance between the pair's markers in its default pose, m}.
        scale_factors: {measurement of the scaling setup: its factor, or ``None`` where no pair was measured
            (its bodies keep the generic size)}.
        measurement_pairs: {measurement: its marker pairs}.
    """

    model: Path
    lengths: SegmentLengths
    model_length_m: dict[tuple[str, str], float]
    scale_factors: dict[str, float | None]
    measurement_pairs: dict[str, tuple[tuple[str, str], ...]]

    def to_dict(self) -> dict:
        """The summary's ``static.segments``: {measurement: {scale, pairs: {"A–B": {length_m, iqr_m, frames,
        model_m}}}}, metres; the pairs measured in the trial only."""
        out = {}
        for measurement, factor in self.scale_factors.items():
            pairs = {}
            for pair in self.measurement_pairs[measurement]:
                i = self.lengths.pairs.index(pair)
                if np.isfinite(self.lengths.length_m[i]) and pair in self.model_length_m:
                    pairs[f"{pair[0]}–{pair[1]}"] = {
                        "length_m": round(float(self.lengths.length_m[i]), 4),
                        "iqr_m": round(float(self.lengths.spread_m[i]), 4), "frames": int(self.lengths.frames[i]),
                        "model_m": round(self.model_length_m[pair], 4)}
            out[measurement] = {"scale": None if factor is None else round(factor, 4), "pairs": pairs}
        return out


def _measurements(tool) -> list[tuple[str, list[tuple[str, str]], list[tuple[str, tuple[str, ...]]]]]:
    """The scaling setup's applied measurements: (name, marker pairs, [(body, axes)])."""
    out = []
    measurements = tool.getModelScaler().getMeasurementSet()
    for i in range(measurements.getSize()):
        m = measurements.get(i)
        if not m.getApply():
            continue
        pairs = [(m.getMarkerPairSet().get(j).getMarkerName(0), m.getMarkerPairSet().get(j).getMarkerName(1))
                 for j in range(m.getMarkerPairSet().getSize())]
        bodies = []
        for j in range(m.getBodyScaleSet().getSize()):
            scale = m.getBodyScaleSet().get(j)
            axes = scale.getAxisNames()
            bodies.append((scale.getName(), tuple(axes.get(k) for k in range(axes.getSize()))))
        out.append((m.getName(), pairs, bodies))
    return out


def _model_lengths(opensim, work: Path, pairs: list[tuple[str, str]]) -> dict[tuple[str, str], float]:
    """{pair: distance (m) between the generic model's markers in its default pose}, for pairs on the model
    (what ScaleTool's measurements compare a static pose with)."""
    model = opensim.Model(str(work / GENERIC_MODEL))
    model.set_MarkerSet(opensim.MarkerSet(str(work / MARKER_SET)))
    state = model.initSystem()
    markers = model.getMarkerSet()
    on_model = {markers.get(i).getName() for i in range(markers.getSize())}
    where = {name: markers.get(name).getLocationInGround(state).to_numpy() for name in on_model}
    return {pair: float(np.linalg.norm(where[pair[0]] - where[pair[1]])) for pair in pairs
            if pair[0] in on_model and pair[1] in on_model}


def scale_model_from_trial(markers: Trajectories, profile: MarkerSetProfile, subject: Subject, work: Path,
                           config: KinematicsConfig) -> DynamicScaling:
    """Scale the generic model from a trial in which the person moves (no static trial, no still window).

    The same ScaleTool setup as :func:`scale_model` (the profile's measurements: which marker pairs scale
    which bodies along which axes), with one difference: each measurement's experimental distances are the
    trial's robust segment lengths (``core.kinematics.dynamic_segment_lengths``) instead of the distances in
    one averaged pose, which a moving trial does not have. Each measurement's factor is the mean over its
    measured pairs of (trial length / generic model length), as ScaleTool computes it; the factors go to
    ScaleTool as a manual scale set. The MarkerPlacer is not run here, so the markers keep the generic marker
    set's places on the scaled bodies (as Pose2Sim does), which a walk reads with offsets of up to +24° of
    knee flexion; ``pipeline.kinematics.run`` then places them per leg on the trial's most upright frames
    (:func:`place_markers_per_side`). Placing them on one frame of the walk with no joint held baked that
    frame's pose in (RRIS walk's markers, RRIS40 set, frames 10–160 of 179: mean RMSE 3.9–9.9°, knee offsets
    up to −25°).

    Args:
        markers: (F, K, 3) metres, Z up.
        work: an empty scratch folder; ``scaled.osim`` is written there.

    Raises:
        NoStaticPose: too few confident frames with the scaling markers.
        KinematicsFailed: OpenSim raised or did not write the scaled model.
    """
    opensim = _opensim()
    work = work.resolve()
    tool = _scale_tool(opensim, profile, subject, work)
    measurements = _measurements(tool)
    pairs = list(dict.fromkeys(pair for _, pairs, _ in measurements for pair in pairs))
    lengths = dynamic_segment_lengths(markers, pairs, config)
    model_length = _model_lengths(opensim, work, pairs)
    factors: dict[str, float | None] = {}
    body_scales: dict[str, list[float]] = {}
    for name, pairs_of, bodies in measurements:
        ratios = [lengths.length_of(p) / model_length[p] for p in pairs_of
                  if p in model_length and np.isfinite(lengths.length_of(p)) and model_length[p] > 0]
        factors[name] = float(np.mean(ratios)) if ratios else None
        for body, axes in bodies:
            scales = body_scales.setdefault(body, [1.0, 1.0, 1.0])
            for axis in axes:
                if ratios:
                    scales["XYZ".index(axis.upper())] = factors[name]
    scaler = tool.getModelScaler()
    scaler.setApply(True)
    order = opensim.ArrayStr()
    order.append("manualScale")
    scaler.setScalingOrder(order)
    for body, scales in body_scales.items():
        scale = opensim.Scale()
        scale.setSegmentName(body)
        scale.setScaleFactors(opensim.Vec3(*scales))
        scale.setApply(True)
        scaler.addScale(scale)
    scaler.setMarkerFileName("Unassigned")
    scaler.setOutputModelFileName(SCALED_MODEL)
    scaler.setOutputScaleFileName("")
    tool.getMarkerPlacer().setApply(False)
    return DynamicScaling(_run_scale_tool(opensim, tool, work), lengths, model_length, factors,
                          {name: tuple(pairs_of) for name, pairs_of, _ in measurements})


#: Model coordinates and bodies of one side end in these suffixes (``Model_Pose2Sim_simple.osim``).
SIDE_SUFFIX = {"right": "_r", "left": "_l"}


def place_markers_per_side(markers: Trajectories, model_path: Path, profile: MarkerSetProfile, subject: Subject,
                           work: Path, windows_s: Mapping[str, tuple[float, float]],
                           held_deg: Mapping[str, Mapping[str, float]], weight: float) -> Path:
    """Place a scaled model's markers on a dynamic trial, once per side, and join the two placements.

    For each side in turn the MarkerPlacer (ScaleTool, scaling off) averages the trial's markers over that
    side's window, solves that pose with the side's coordinates in ``held_deg`` held (the other side's joints
    free, so its markers cost the pose little) and moves the markers onto the measured ones
    (ALGORITHMS.md §9). The joined model takes the markers of a side's bodies (``*_r`` / ``*_l``) from that
    side's placement and those of the unsided bodies (pelvis, torso, head) as the mean of both (placing them
    from one side only, and the other side with them fixed, was worse: RRIS walk, video path, 6.3° mean
    against 4.3°).

    Args:
        markers: (F, K, 3) metres, Z up.
        model_path: the scaled model in ``work`` (:func:`scale_model_from_trial`), overwritten with the
            placed markers.
        windows_s: {"right" | "left": (start_s, end_s)}, the frames averaged.
        held_deg: {side: {model coordinate: degrees}}.
        weight: the coordinate tasks' weight.

    Returns:
        ``model_path``. The solved poses are ``static_pose_right.mot`` and ``static_pose_left.mot`` in
        ``work``.

    Raises:
        KinematicsFailed: OpenSim raised or did not write a placed model.
    """
    opensim = _opensim()
    work = work.resolve()
    write_trc(markers, work / "placement.trc", y_up=True)
    shutil.copyfile(model_path, work / "unplaced.osim")
    placed = {}
    for side, (start_s, end_s) in windows_s.items():
        tool = _scale_tool(opensim, profile, subject, work)
        tool.getGenericModelMaker().setModelFileName("unplaced.osim")
        tool.getGenericModelMaker().setMarkerSetFileName("Unassigned")
        tool.getModelScaler().setApply(False)
        placer = tool.getMarkerPlacer()
        placer.setApply(True)
        placer.setMarkerFileName("placement.trc")
        placer.setTimeRange(_time_range(opensim, start_s, end_s))
        placer.setOutputModelFileName(f"placed_{side}.osim")
        placer.setOutputMotionFileName(f"static_pose_{side}.mot")
        placer.setOutputMarkerFileName("")
        _hold_neutral(opensim, placer, held_deg[side], weight)
        tool.printToXML(str(work / f"place_{side}.xml"))
        _run("marker placement", lambda side=side: opensim.ScaleTool(str(work / f"place_{side}.xml")).run())
        _check_output("marker placement", work / f"placed_{side}.osim")
        placed[side] = opensim.Model(str(work / f"placed_{side}.osim"))   # kept: its marker set is a view
    joined = opensim.Model(str(work / "unplaced.osim"))
    for i in range(joined.getMarkerSet().getSize()):
        marker = joined.getMarkerSet().get(i)
        body = marker.getParentFrameName()
        sources = [side for side in placed if body.endswith(SIDE_SUFFIX[side])] or list(placed)
        if all(placed[side].getMarkerSet().contains(marker.getName()) for side in sources):
            where = np.mean([placed[side].getMarkerSet().get(marker.getName()).get_location().to_numpy()
                             for side in sources], axis=0)
            marker.set_location(opensim.Vec3(*where))
    joined.printToXML(str(model_path))
    _check_output("marker placement", model_path)
    return model_path


def static_pose_deg(work: Path, coordinates: Sequence[str], pose_file: str = STATIC_POSE) -> dict[str, float]:
    """The static pose as the MarkerPlacer solved it (``pose_file`` in ``work``, by default
    ``static_pose.mot`` of :func:`scale_model`): {coordinate: degrees} for those of ``coordinates`` it holds;
    empty when it wrote no pose."""
    path = work / pose_file
    if not path.is_file():
        return {}
    _, columns, values = read_storage(path)
    out = {}
    for name in coordinates:
        column = next((i for i, c in enumerate(columns) if c.endswith(f"/{name}/value")), None)
        if column is not None:
            out[name] = round(float(np.degrees(values[0, column])), 3)
    return out


@dataclass(frozen=True)
class InverseKinematics:
    """IK's result: the angles, the motion file and model, per-marker residuals and the time it took.

    Attributes:
        angles: (F, C) degrees (metres for the pelvis translations).
        motion: the ``.mot`` file in the scratch folder.
        residuals_mm: {marker: (F,) distance between the model's and the measured marker, mm; NaN where the
            marker was missing}.
        seconds: wall time of ``InverseKinematicsTool.run()``.
    """

    angles: JointAngles
    motion: Path
    residuals_mm: dict[str, np.ndarray]
    seconds: float


def _model_markers(opensim, model_path: Path) -> set[str]:
    model = opensim.Model(str(model_path))
    markers = model.getMarkerSet()
    return {markers.get(i).getName() for i in range(markers.getSize())}


#: Chunked IK: frames each chunk solves before its own, starting from the model's default pose, whose
#: solutions it discards, so that its first own frame starts from a pose of the motion as the serial solve's
#: frames do (each from the previous frame's solution). OpenSim's solution still depends on where it starts:
#: on RRIS's walk (RRIS40 set, 200 Hz) a solve started 200 frames late differs from the serial one by 0.02–0.5°
#: (worst coordinate) in every later frame, up to 1.4° (arm rotation) and 1.3° (subtalar), however long the
#: lead-in and whatever the setup's ``accuracy`` below 1e-5 (the same angles bit for bit at 1e-5, 1e-7, 1e-9).
IK_LEAD_IN_FRAMES = 20
#: Chunked IK: fewest own frames of a chunk (below, fewer chunks: a chunk's process start, OpenSim's import
#: and model loading cost ≈ 1–2 s).
IK_MIN_CHUNK_FRAMES = 300


#: IK of more frames than this runs in a child process even as one chunk: OpenSim's solve holds Python's global
#: interpreter lock throughout (its SWIG call does not release it), so the worker's heartbeat thread
#: (``workers/anatomocap_workers/runtime.py``) wrote nothing for the whole solve, and a minute at 60 fps (25 s on
#: a quiet core, 130 s under load) outlasted ``job_heartbeat_timeout_s`` (60 s): the sweeper took the job for
#: lost and it failed with ``worker-lost`` (issue 31's 1-minute trial through the service). Below it the solve
#: takes a few seconds and a process start (≈ 1–2 s) would dominate.
IK_IN_PROCESS_MAX_FRAMES = 600


def ik_chunks(n_frames: int, workers: int) -> list[tuple[int, int, int]]:
    """How IK of ``n_frames`` is split over ``workers`` processes: (first frame solved, first own frame, end)
    per chunk, own frames [first own, end) covering every frame once, each chunk but the first led in by
    :data:`IK_LEAD_IN_FRAMES`; one chunk when the frames are too few for more of
    :data:`IK_MIN_CHUNK_FRAMES`."""
    count = max(1, min(workers, n_frames // IK_MIN_CHUNK_FRAMES))
    edges = np.linspace(0, n_frames, count + 1).round().astype(int)
    return [(max(int(a) - IK_LEAD_IN_FRAMES, 0), int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def inverse_kinematics(markers: Trajectories, model_path: Path, profile: MarkerSetProfile, work: Path,
                       name: str = "trial", *, workers: int = 1) -> InverseKinematics:
    """OpenSim IK of ``markers`` on the scaled model with the profile's IK setup (task weights).

    Tasks of markers that are absent from the trial or from the model are switched off. With ``workers`` > 1
    the frames are split into chunks (:func:`ik_chunks`) solved at once in processes, each warmed up on the
    frames before its own; their motions are joined into one ``.mot`` (its rows as OpenSim wrote them). A trial
    of more than :data:`IK_IN_PROCESS_MAX_FRAMES` is solved in a child process even as one chunk (the same
    angles: the same solve), so that the caller's threads run meanwhile. The chunks' processes are spawned, so
    they import the caller's main module: a script calling this needs an ``if __name__ == "__main__":`` guard
    (without one the spawned processes run the script again).

    Args:
        markers: (F, K, 3) metres, Z up.
        model_path: a scaled model in ``work`` (``scale_model``).
        name: stem of the files written in ``work``.
        workers: processes solving chunks at once (1: one solve, in this process up to
            :data:`IK_IN_PROCESS_MAX_FRAMES` frames).

    Raises:
        KinematicsFailed: OpenSim raised, wrote no motion, or no marker task is left.
    """
    chunks = ik_chunks(markers.n_frames, workers)
    if len(chunks) == 1 and markers.n_frames <= IK_IN_PROCESS_MAX_FRAMES:
        return _solve_ik(markers, model_path, profile, work, name)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from anatomocap.pipeline.processes import children_allowed

    work = work.resolve()
    parts = []
    for index, (first, _, end) in enumerate(chunks):
        folder = work / f"{name}_chunk{index}"
        folder.mkdir(exist_ok=True)
        parts.append((markers.frames(first, end), model_path.resolve(), profile, folder, name))
    started = time.perf_counter()
    with children_allowed(), ProcessPoolExecutor(len(chunks), mp_context=multiprocessing.get_context("spawn")) as pool:
        solved = list(pool.map(_solve_ik, *zip(*parts, strict=True)))
    seconds = time.perf_counter() - started
    own = [slice(start - first, end - first) for first, start, end in chunks]
    angles = JointAngles(np.concatenate([ik.angles.time_s[rows] for ik, rows in zip(solved, own, strict=True)]),
                         solved[0].angles.names,
                         np.concatenate([ik.angles.values[rows] for ik, rows in zip(solved, own, strict=True)]),
                         {"source": str(work / f"{name}.mot")})
    motion = join_storage_rows([(ik.motion, rows) for ik, rows in zip(solved, own, strict=True)], work / f"{name}.mot")
    residuals = {marker: np.concatenate([ik.residuals_mm[marker][rows] for ik, rows in zip(solved, own, strict=True)])
                 for marker in solved[0].residuals_mm}
    return InverseKinematics(angles, motion, residuals, seconds)


def _solve_ik(markers: Trajectories, model_path: Path, profile: MarkerSetProfile, work: Path,
              name: str) -> InverseKinematics:
    """One InverseKinematicsTool run over all of ``markers`` (see :func:`inverse_kinematics`)."""
    opensim = _opensim()
    work = work.resolve()
    trc = work / f"{name}.trc"
    write_trc(markers, trc, y_up=True)
    setup = work / f"{name}_ik_generic.xml"
    _copy_resource(profile.ik_setup, setup)
    tool = opensim.InverseKinematicsTool(str(setup))
    usable = _model_markers(opensim, model_path) & set(markers.names)
    tasks = tool.getIKTaskSet()
    applied = 0
    for i in range(tasks.getSize()):
        task = tasks.get(i)
        if opensim.IKMarkerTask.safeDownCast(task) is not None:
            task.setApply(task.getName() in usable and task.getApply())
            applied += task.getApply()
    if applied == 0:
        raise KinematicsFailed("no marker of the trial is both in the marker set and on the model",
                               step="inverse-kinematics")
    tool.set_model_file(str(model_path.resolve()))
    tool.setMarkerDataFileName(trc.name)
    tool.setStartTime(float(markers.time_s[0]))
    tool.setEndTime(float(markers.time_s[-1]))
    tool.setOutputMotionFileName(f"{name}.mot")
    tool.setResultsDir(".")
    tool.set_report_errors(True)
    tool.set_report_marker_locations(True)
    tool.setName(name)
    run_setup = work / f"{name}_ik_setup.xml"
    tool.printToXML(str(run_setup))
    started = time.perf_counter()
    _run("inverse-kinematics", lambda: opensim.InverseKinematicsTool(str(run_setup)).run())
    seconds = time.perf_counter() - started
    motion = work / f"{name}.mot"
    _check_output("inverse-kinematics", motion)
    angles = read_mot(motion)
    return InverseKinematics(angles, motion, _residuals_mm(markers, work / f"{name}_ik_model_marker_locations.sto",
                                                          sorted(usable)), seconds)


def _residuals_mm(markers: Trajectories, locations: Path, names: list[str]) -> dict[str, np.ndarray]:
    """Per marker, (F,) distance (mm) between IK's model marker (``*_tx/_ty/_tz`` in ground, Y up) and the
    measured one."""
    _check_output("inverse-kinematics", locations)
    _, columns, values = read_storage(locations)
    measured = markers.points[..., list(Y_UP_AXES)]
    out = {}
    for name in names:
        try:
            cols = [columns.index(f"{name}_t{axis}") for axis in "xyz"]
        except ValueError:
            continue
        model_points = values[:, cols]
        n = min(len(model_points), markers.n_frames)
        out[name] = np.linalg.norm(model_points[:n] - measured[:n, markers.index(name)], axis=-1) * 1e3
    return out
