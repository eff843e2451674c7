"""The ``detect`` stage on files: one video per camera in, the detections ``.npz`` contract out.

1. :func:`match_videos` pairs each video with the calibration camera of the same file stem (compared without
   case and punctuation, so ``cam01.mp4`` is camera ``cam_01``);
2. :func:`check_videos` reads every container before any work: same frame count and frame rate on all cameras,
   image sizes that fit the calibration;
3. :func:`detect_videos` runs the detector on each camera, one camera per core at once (MediaPipe in a pool of
   processes, as its per-frame Python work holds the GIL; the anatomical model in threads, as torch releases
   it), each video's frames decoded once, as they are detected (the check before decodes only the first);
   each finished camera's people go to a part file in a
   work folder, and the subject is chosen across cameras
   (:func:`~anatomocap.core.detection.association.associate_subject`: consistent with its 3D pose in the
   previous frame). A rerun with the same work folder takes the finished cameras from their
   parts (checked against the video's SHA-256 and the detector) and redoes only the others; a camera that
   fails (truncated video, nobody in view) does not discard the other cameras' parts.

Detector specs (:func:`parse_detector`): ``mediapipe`` (bundled) or ``rcnn:PATH`` (the anatomical model from a
lab's checkpoint, optionally ``rcnn:PATH@SHA256`` to insist on the registered checksum).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from anatomocap.core.camera import Rig, camera_name_key, matching_camera_name
from anatomocap.core.cores import usable_cores
from anatomocap.core.detection import DEFAULT_FRAME_STEP, MAX_FRAME_STEP
from anatomocap.core.detection.association import Candidates, associate_subject
from anatomocap.core.detection.base import Detector
from anatomocap.core.detection.interpolation import interpolate_skipped
from anatomocap.core.detections import Detections
from anatomocap.core.errors import DetectionFailed, InvalidConfig, InvalidVideo, NoPersonDetected
from anatomocap.core.extras import require_torch
from anatomocap.io._files import atomic_path, file_sha256
from anatomocap.io.detections_npz import write_detections
from anatomocap.io.video import VideoInfo, probe_video, read_frames
from anatomocap.pipeline.processes import children_allowed

#: A decoded video may be this many pixels narrower or shorter than the calibrated image (codecs crop the
#: padding to a multiple of 16); the pixels are taken to share the calibrated image's top-left origin.
SIZE_TOLERANCE_PX = 16

#: progress(camera, frames done, frame count)
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class DetectorSpec:
    """Which detector to run: ``kind`` ``"mediapipe"`` or ``"rcnn"``; ``checkpoint`` and its expected
    ``sha256`` for ``rcnn``; ``device`` and ``batch_size`` for the anatomical model; ``frame_step``: the
    detector runs on every ``frame_step``-th frame, the frames between interpolated (:func:`detect_camera`;
    default :data:`DEFAULT_FRAME_STEP`)."""

    kind: str
    checkpoint: Path | None = None
    sha256: str | None = None
    device: str = "cpu"
    batch_size: int = 1
    frame_step: int = DEFAULT_FRAME_STEP

    def __post_init__(self) -> None:
        if not 1 <= self.frame_step <= MAX_FRAME_STEP:
            raise InvalidConfig(f"frame step must be 1 to {MAX_FRAME_STEP} (detect every n-th frame), got "
                                f"{self.frame_step}", field="frame_step")

    def label(self) -> str:
        """Identity of the detector for part files and provenance (the checkpoint's checksum for rcnn)."""
        return "mediapipe-pose-full" if self.kind == "mediapipe" else f"keypoint-rcnn:{self.sha256}"

    def build(self) -> Detector:
        """A fresh detector for one camera."""
        if self.kind == "mediapipe":
            from anatomocap.core.detection.mediapipe_pose import MediaPipePoseDetector

            return MediaPipePoseDetector()
        require_torch("the anatomical detector")
        from anatomocap.core.detection.rcnn_detector import KeypointRcnnDetector
        from anatomocap.core.markerset import KEYPOINTS67
        from anatomocap.io.keypoint_checkpoint import load_checkpoint

        loaded = load_checkpoint(self.checkpoint, keypoint_names=KEYPOINTS67, sha256=self.sha256)
        return KeypointRcnnDetector(loaded.model, loaded.keypoint_names, name=f"keypoint-rcnn:{loaded.sha256}",
                                    device=self.device, batch_size=self.batch_size)


def parse_detector(spec: str, *, device: str = "cpu", batch_size: int | None = None,
                   frame_step: int = DEFAULT_FRAME_STEP) -> DetectorSpec:
    """``mediapipe`` | ``rcnn:PATH`` | ``rcnn:PATH@SHA256`` → :class:`DetectorSpec`.

    For rcnn the checkpoint's checksum is computed now (or checked against the one given), and its keypoint
    set is checked when the first camera builds the model.

    Raises:
        InvalidConfig: another detector name, rcnn without a path, a frame step outside 1…10.
        InvalidCheckpoint: the checkpoint file is missing or its checksum differs from the one given.
    """
    if spec == "mediapipe":
        return DetectorSpec("mediapipe", frame_step=frame_step)
    if spec.startswith("rcnn:") and len(spec) > 5:
        require_torch("the anatomical detector")
        from anatomocap.io.keypoint_checkpoint import read_checkpoint_payload

        path_text, _, expected = spec[5:].partition("@")
        _, sha256 = read_checkpoint_payload(path_text, sha256=expected or None)
        return DetectorSpec("rcnn", checkpoint=Path(path_text), sha256=sha256, device=device,
                            batch_size=batch_size or (8 if device.startswith("cuda") else 1), frame_step=frame_step)
    raise InvalidConfig(f"unknown detector {spec!r}: use 'mediapipe' or 'rcnn:PATH' (a Keypoint R-CNN checkpoint)",
                        field="detector")


def source_stem(path: Path) -> str:
    """The camera part of a video or JSON folder name: ``cam01.mp4`` → ``cam01``, ``cam01_json`` → ``cam01``."""
    stem = path.name.split(".")[0]
    return stem[:-5] if stem.endswith("_json") and path.is_dir() else stem


def match_videos(videos: Sequence[str | os.PathLike], rig: Rig) -> dict[str, Path]:
    """{calibration camera: source}, matching each video's (or JSON folder's) name to a camera name: the same
    name, or the only camera whose name is the same without case and punctuation.

    Raises:
        InvalidVideo: a source for no camera of the calibration, two for one camera, fewer than two.
    """
    matched: dict[str, Path] = {}
    for video in map(Path, videos):
        stem = source_stem(video)
        camera = matching_camera_name(stem, rig.names)
        if camera is None:
            raise InvalidVideo(f"{video.name}: no camera of the calibration is named like {stem!r}; the calibration "
                               f"has {list(rig.names)}", source=str(video), calibration_cameras=list(rig.names))
        if camera in matched:
            raise InvalidVideo(f"two sources for camera {camera!r}: {matched[camera].name} and {video.name}",
                               source=str(video), camera=camera)
        matched[camera] = video
    if len(matched) < 2:
        raise InvalidVideo(f"triangulation needs at least two cameras, got {len(matched)}", cameras=list(matched))
    return {name: matched[name] for name in rig.names if name in matched}


def check_videos(videos: dict[str, Path], rig: Rig, *, synchronised: bool = True
                 ) -> tuple[dict[str, VideoInfo], list[str]]:
    """Probe every video and check them against each other and the calibration.

    Args:
        synchronised: the cameras were started together (frame k of every camera exposed together): their
            frame counts and rates must agree. False for cameras to be synchronised from the motion
            (``core.synchronisation``): lengths and rates may differ.

    Returns:
        ({camera: info}, warnings) — a warning for each video a little smaller than its calibrated image.

    Raises:
        InvalidVideo: an unreadable video; frame counts or frame rates that differ between synchronised cameras
            (all named, with their values; the error says how to synchronise them); an image size that does
            not fit the calibration.
    """
    infos = {camera: probe_video(path) for camera, path in videos.items()}
    counts = {camera: info.frame_count for camera, info in infos.items()}
    if synchronised and len(set(counts.values())) > 1:
        raise InvalidVideo(f"the cameras' videos have different frame counts: {counts}; frame k of every camera "
                           f"must be exposed together (cameras not started together: synchronise them, "
                           f"docs/synchronisation.md)",
                           frame_counts=counts)
    rates = {camera: info.frame_rate for camera, info in infos.items()}
    reference = next(iter(rates.values()))
    if synchronised and any(abs(rate - reference) > 1e-3 * reference for rate in rates.values()):
        raise InvalidVideo(f"the cameras' videos have different frame rates: {rates} (cameras not started "
                           f"together: synchronise them, docs/synchronisation.md)", frame_rates=rates)
    warnings = [warning for camera, info in infos.items()
                if (warning := check_video_size(info, camera, rig[camera].size_px)) is not None]
    return infos, warnings


def check_video_size(info: VideoInfo, camera: str, size_px: tuple[int, int]) -> str | None:
    """Check that a video fits its camera's calibrated image ``size_px`` (width, height), or is at most
    ``SIZE_TOLERANCE_PX`` smaller (codec padding).

    Returns:
        A warning when the video is a little smaller (pixels then share the top-left origin), else None.

    Raises:
        InvalidVideo: another size (``camera``, ``video_size_px``, ``calibration_size_px``).
    """
    width, height = size_px
    short_x, short_y = width - info.width_px, height - info.height_px
    if not (0 <= short_x <= SIZE_TOLERANCE_PX and 0 <= short_y <= SIZE_TOLERANCE_PX):
        raise InvalidVideo(f"{info.path.name}: the video is {info.width_px}×{info.height_px} px but camera "
                           f"{camera!r} is calibrated at {width}×{height} px", source=str(info.path),
                           camera=camera, video_size_px=[info.width_px, info.height_px],
                           calibration_size_px=[width, height])
    if short_x or short_y:
        return (f"{info.path.name} is {info.width_px}×{info.height_px} px, camera {camera!r} is calibrated "
                f"at {width}×{height} px: pixels taken to share the top-left origin")
    return None


def _part_path(work_dir: Path, camera: str) -> Path:
    return work_dir / f"{camera_name_key(camera) or 'camera'}-{hashlib.sha256(camera.encode()).hexdigest()[:8]}.npz"


def _read_part(path: Path, video_sha256: str, detector: str, frame_step: int,
               ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]] | None:
    """The candidates (keypoints, boxes) and keypoint names of a finished camera, if its part matches this video,
    detector and frame step."""
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta_json"]))
            keypoints, boxes = data["keypoints"], data["boxes_px"]
    except (OSError, ValueError, KeyError):
        return None
    if (meta.get("video_sha256") != video_sha256 or meta.get("detector") != detector
            or meta.get("frame_step", 1) != frame_step):
        return None
    return keypoints, boxes, tuple(meta["keypoint_names"])


#: People kept per frame and camera for the cross-camera choice of the subject (the best-scoring ones).
MAX_PEOPLE = 5


def detect_camera(camera: str, info: VideoInfo, detector: Detector, *, frame_step: int = 1,
                  progress: Progress | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The people in one camera's video, best first.

    Args:
        frame_step: the detector runs on every ``frame_step``-th frame and the last; the frames between are
            interpolated (``core.detection.interpolation.interpolate_skipped``).

    Returns:
        (keypoints (F, P, K, 3) float32 x_px, y_px, confidence, boxes_px (F, P, 4)), P = :data:`MAX_PEOPLE`;
        NaN where a keypoint is not seen and in the rows of people not there.

    Raises:
        InvalidVideo: the video is truncated.
        NoPersonDetected: nobody was found in any frame.
    """
    n_keypoints = len(detector.keypoint_names)
    keypoints = np.full((info.frame_count, MAX_PEOPLE, n_keypoints, 3), np.nan, np.float32)
    keypoints[..., 2] = 0.0
    boxes = np.full((info.frame_count, MAX_PEOPLE, 4), np.nan, np.float32)
    detected = np.zeros(info.frame_count, bool)
    for indices, frames in read_frames(info, batch_size=detector.batch_size, step=frame_step):
        for index, people in zip(indices, detector.detect(frames), strict=True):
            n = min(len(people.scores), MAX_PEOPLE)
            keypoints[index, :n] = people.keypoints[:n]
            boxes[index, :n] = people.boxes_px[:n]
        detected[indices] = True
        if progress is not None:
            progress(camera, indices[-1] + 1, info.frame_count)
    if not np.isfinite(boxes[..., 0]).any():
        raise NoPersonDetected(f"camera {camera!r} ({info.path.name}): the detector found nobody in any of the "
                               f"{info.frame_count} frames", camera=camera, source=str(info.path))
    if frame_step > 1:
        interpolate_skipped(keypoints, boxes, detected)
    return keypoints, boxes


def default_workers() -> int:
    """Cameras to detect at once: one per core this process may use."""
    return usable_cores()


#: How often the cameras' frame counters are read and handed to the progress callback, seconds.
PROGRESS_INTERVAL_S = 0.25


#: How often a detection process checks that the process that started it is still there, seconds.
STARTER_CHECK_S = 1.0


class DetectionStopped(Exception):
    """A camera's detection stopped early: the caller gave up (its progress callback raised)."""


@dataclass(frozen=True)
class _Counters:
    """What the cameras running at once share with the caller: ``frames_done`` (C,) per camera (a shared
    array between processes), and ``stop``, set when the caller gives up."""

    frames_done: Any
    stop: Any


#: In a detection process: the counters it was started with.
_process_counters: _Counters | None = None


def _exit_without_starter(starter_pid: int) -> None:
    while True:
        try:
            os.kill(starter_pid, 0)
        except ProcessLookupError:
            os._exit(1)
        time.sleep(STARTER_CHECK_S)


def _start_detection_process(frames_done: Any, stop: Any, starter_pid: int) -> None:
    """A detection process's start: keep the counters, and exit (within :data:`STARTER_CHECK_S`) once the
    process that asked for it (``starter_pid``; its parent is the fork server) is gone — killed at its time
    limit, say — whether detecting or idle; the fork server then exits with its last process."""
    global _process_counters
    _process_counters = _Counters(frames_done, stop)
    threading.Thread(target=_exit_without_starter, args=(starter_pid,), name="starter-watch", daemon=True).start()


@dataclass(frozen=True)
class _CameraJob:
    """One camera to detect: its position in the counters, its video, and the part file to write."""

    index: int
    camera: str
    info: VideoInfo
    video_sha256: str
    part: Path


def _detect_into_part(job: _CameraJob, spec: DetectorSpec, counters: _Counters | None = None) -> dict | None:
    """Detect one camera and write its part file (run in a detection process, or a thread with ``counters``).

    Returns:
        None when the part is written, else the camera's problem document (truncated video, nobody seen).

    Raises:
        DetectionStopped: the caller gave up.
    """
    shared = counters if counters is not None else _process_counters

    def counted(_camera: str, done: int, _total: int) -> None:
        shared.frames_done[job.index] = done
        if shared.stop.is_set():
            raise DetectionStopped(f"camera {job.camera!r}: detection stopped at frame {done}")

    try:
        detector = spec.build()
        try:
            keypoints, boxes = detect_camera(job.camera, job.info, detector, frame_step=spec.frame_step,
                                             progress=counted)
        finally:
            detector.close()
    except (InvalidVideo, NoPersonDetected) as exc:
        return exc.to_problem()
    meta = {"video_sha256": job.video_sha256, "detector": spec.label(), "frame_step": spec.frame_step,
            "camera": job.camera, "keypoint_names": list(detector.keypoint_names)}
    with atomic_path(job.part) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, keypoints=keypoints, boxes_px=boxes, meta_json=np.array(json.dumps(meta)))
    return None


#: What a detection process needs, imported once by the fork server that starts the detection processes.
DETECTION_PROCESS_MODULES = ("anatomocap.pipeline.detect", "mediapipe.python.solutions.pose")


def _process_context() -> multiprocessing.context.BaseContext:
    """Detection processes come from a fork server (a clean process that has imported
    :data:`DETECTION_PROCESS_MODULES`: forking the caller itself is unsafe once native threads, MediaPipe's
    among them, have run in it), else are spawned."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(DETECTION_PROCESS_MODULES))
    return context


def start_detection_server() -> None:
    """Start the fork server of the detection processes now, so that its imports (about 2 s) are done before
    the first detection needs it (the workers call this as their pool's processes start)."""
    if _process_context().get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def _camera_pool(spec: DetectorSpec, workers: int, n_cameras: int) -> tuple[Executor, _Counters, bool]:
    """The executor the cameras run in, the counters they share, and whether it is a pool of processes.

    MediaPipe runs in processes (its Python per-frame work holds the GIL; see :func:`_process_context`); the
    anatomical model in threads (torch releases the GIL, and one process keeps one CUDA context).
    """
    workers = max(1, min(workers, n_cameras))
    if spec.kind == "mediapipe" and workers > 1:
        context = _process_context()
        frames_done, stop = context.Array("q", n_cameras, lock=False), context.Event()
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_start_detection_process,
                                   initargs=(frames_done, stop, os.getpid()))
        return pool, _Counters(frames_done, stop), True
    return ThreadPoolExecutor(workers), _Counters([0] * n_cameras, threading.Event()), False


def _run_cameras(jobs: list[_CameraJob], spec: DetectorSpec, workers: int, frame_counts: list[int],
                 progress: Progress | None) -> dict[str, dict]:
    """Detect the cameras of ``jobs``, ``workers`` at once, reporting every camera's frames done (jobs'
    positions index ``frame_counts``) every :data:`PROGRESS_INTERVAL_S`; each writes its part file.

    Returns:
        {camera: problem document} of the cameras that failed.

    Raises:
        whatever ``progress`` raises (the cameras still running are stopped first), DetectionStopped.
    """
    failures: dict[str, dict] = {}
    pool, counters, in_processes = _camera_pool(spec, workers, len(frame_counts))
    with pool:
        with children_allowed():
            futures = {(pool.submit(_detect_into_part, job, spec) if in_processes
                        else pool.submit(_detect_into_part, job, spec, counters)): job for job in jobs}
        pending = set(futures)
        try:
            while pending:
                finished, pending = wait(pending, timeout=PROGRESS_INTERVAL_S, return_when=FIRST_COMPLETED)
                for future in finished:
                    problem = future.result()
                    if problem is not None:
                        failures[futures[future].camera] = problem
                if progress is not None:
                    for job in jobs:
                        progress(job.camera, counters.frames_done[job.index], frame_counts[job.index])
        except BaseException:
            counters.stop.set()
            for future in pending:
                future.cancel()
            raise
    return failures


def detect_videos(rig: Rig, videos: dict[str, Path], spec: DetectorSpec, work_dir: str | os.PathLike, *,
                  workers: int = 1, progress: Progress | None = None,
                  checksums: Mapping[str, str] | None = None, synchronised: bool = True) -> Detections:
    """Detect keypoints in every camera's video.

    Args:
        rig: the calibration (its cameras name the videos; see :func:`match_videos`).
        videos: {camera: video path}.
        spec: the detector.
        work_dir: where finished cameras are kept (reused by a rerun).
        workers: cameras processed at once (processes for MediaPipe, threads for the anatomical model).
        progress: called with every camera's frames done every :data:`PROGRESS_INTERVAL_S` (from this
            thread; what it raises stops the cameras still running and is raised here).
        checksums: {camera: SHA-256 of its video} where already known (else each video is hashed).
        synchronised: see :func:`check_videos`; False accepts cameras of different lengths and rates, padded
            with NaN to the longest, their ``frame_counts`` and ``frame_rates`` in the metadata.

    Returns:
        Detections (C, F, K, 3) in the rig's camera order, ``metadata``: detector, ``frame_step``, video
        checksums and codecs,
        warnings, ``simulated: False``, per camera the share of frames with anyone detected
        (``frames_with_people``) and with the subject chosen (``frames_with_subject``: a person inconsistent
        with the other cameras is not taken).

    Raises:
        InvalidVideo: see :func:`check_videos` (nothing is detected then).
        DetectionFailed: some cameras failed (``failures``: each camera's problem); the others' parts are kept.
        InvalidCheckpoint: the anatomical model does not load.
    """
    infos, warnings = check_videos(videos, rig, synchronised=synchronised)
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    label = spec.label()
    cameras = list(infos)
    known = dict(checksums or {})
    hashes = {camera: known.get(camera) or file_sha256(infos[camera].path) for camera in cameras}
    done = {camera: part for camera in cameras
            if (part := _read_part(_part_path(work, camera), hashes[camera], label, spec.frame_step)) is not None}
    frame_counts = [infos[camera].frame_count for camera in cameras]
    jobs = [_CameraJob(index, camera, infos[camera], hashes[camera], _part_path(work, camera))
            for index, camera in enumerate(cameras) if camera not in done]
    if progress is not None:
        for camera in done:
            progress(camera, infos[camera].frame_count, infos[camera].frame_count)
    failures = _run_cameras(jobs, spec, workers, frame_counts, progress) if jobs else {}
    for job in jobs:
        if job.camera not in failures:
            done[job.camera] = _read_part(job.part, job.video_sha256, label, spec.frame_step)
    if failures:
        problems = dict(sorted(failures.items()))
        raise DetectionFailed(
            f"detection failed for camera(s) {sorted(problems)}: "
            + "; ".join(p["detail"] for p in problems.values())
            + f". The other cameras' results are kept in {work} and are not redone on a rerun.",
            failures=problems, finished=sorted(done))
    keypoint_names = done[cameras[0]][2]
    candidates = Candidates(_padded([done[camera][0] for camera in cameras]),
                            _padded([done[camera][1] for camera in cameras]))
    keypoints = associate_subject(rig.subset(cameras), candidates)
    first = infos[cameras[0]]
    found = np.isfinite(candidates.boxes_px[..., 0]).any(axis=2).mean(axis=1)
    chosen = np.isfinite(keypoints[..., 0]).any(axis=2).mean(axis=1)
    metadata = {"detector": label, "frame_step": spec.frame_step, "simulated": False, "warnings": warnings,
                "frames_with_people": dict(zip(cameras, found.round(4).tolist(), strict=True)),
                "frames_with_subject": dict(zip(cameras, chosen.round(4).tolist(), strict=True)),
                "videos": {camera: {"file": infos[camera].path.name, "sha256": hashes[camera],
                                    "codec": infos[camera].codec,
                                    "size_px": [infos[camera].width_px, infos[camera].height_px]}
                           for camera in cameras}}
    if not synchronised:
        metadata["frame_counts"] = {camera: infos[camera].frame_count for camera in cameras}
        metadata["frame_rates"] = {camera: infos[camera].frame_rate for camera in cameras}
    return Detections(keypoints, tuple(cameras), keypoint_names, first.frame_rate, metadata)


def _padded(per_camera: list[np.ndarray]) -> np.ndarray:
    """Cameras' (F_c, ...) arrays stacked to (C, max F_c, ...), NaN after each camera's last frame (confidence 0
    where the last axis is x, y, confidence)."""
    longest = max(a.shape[0] for a in per_camera)
    if all(a.shape[0] == longest for a in per_camera):
        return np.stack(per_camera)
    out = np.full((len(per_camera), longest) + per_camera[0].shape[1:], np.nan, per_camera[0].dtype)
    for c, a in enumerate(per_camera):
        out[c, :a.shape[0]] = a
    return out


def detect_files(calibration_path: str | os.PathLike, videos: Sequence[str | os.PathLike], spec: DetectorSpec,
                 output_path: str | os.PathLike, *, work_dir: str | os.PathLike | None = None, workers: int = 1,
                 progress: Progress | None = None, synchronised: bool = True) -> Detections:
    """:func:`detect_videos` on files: read the calibration, match the videos, write the detections ``.npz``
    (``synchronised``: see :func:`detect_videos`).

    ``work_dir`` defaults to ``<output>.parts`` beside the output; it is removed once the output is written.
    """
    from anatomocap.io.calibration import read_calibration

    rig = read_calibration(calibration_path)
    matched = match_videos(videos, rig)
    output = Path(output_path)
    work = Path(work_dir) if work_dir is not None else output.with_name(output.name + ".parts")
    detections = detect_videos(rig, matched, spec, work, workers=workers, progress=progress,
                               synchronised=synchronised)
    write_detections(detections, output)
    if work_dir is None:
        for part in work.glob("*.npz"):
            part.unlink()
        work.rmdir()
    return detections


def simulate_detections(calibration_path: str | os.PathLike, recording: str | os.PathLike, output_path: str |
                        os.PathLike, *, frame_rate: float = 50.0, seed: int = 0,
                        corruption: str = "default") -> Detections:
    """The simulator backend: a marker-based recording (or ``procedural``) projected into the calibration's
    cameras at each video frame's mid-exposure and corrupted like a detector (``core.synthetic``), written as
    the detections contract with ``simulated: True`` in its metadata (every later file says SIMULATED).

    Raises:
        InvalidTrajectories, UnknownMarkers: a recording that cannot be read or has no RRIS40 marker.
    """
    from anatomocap.core.synthetic.corruption import CorruptionModel
    from anatomocap.core.synthetic.scene import simulate_scene
    from anatomocap.io.calibration import read_calibration
    from anatomocap.pipeline.simulate import source_trajectories

    rig = read_calibration(calibration_path)
    truth = source_trajectories(recording, seed=seed)
    scene = simulate_scene(truth, rig, CorruptionModel.preset(corruption), np.random.default_rng(seed),
                           frame_rate=frame_rate)
    detections = scene.detections
    metadata = {**detections.metadata, "detector": f"simulated:{Path(str(recording)).name}"}
    detections = Detections(detections.keypoints, detections.camera_names, detections.keypoint_names,
                            detections.frame_rate, metadata)
    write_detections(detections, output_path)
    return detections


def openpose_detections(calibration_path: str | os.PathLike, folders: Sequence[str | os.PathLike],
                        output_path: str | os.PathLike, *, frame_rate: float, layout: str = "BODY_25B",
                        ) -> Detections:
    """Detections produced elsewhere: one OpenPose JSON folder per camera (``cam01_json``, …), matched to the
    calibration's cameras like videos, written as the detections contract."""
    from anatomocap.io.calibration import read_calibration
    from anatomocap.io.openpose_json import read_openpose_folders

    rig = read_calibration(calibration_path)
    detections = read_openpose_folders(match_videos(folders, rig), frame_rate, layout)
    write_detections(detections, output_path)
    return detections
