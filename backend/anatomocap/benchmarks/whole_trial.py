"""A whole trial at the speed of the capture (issue #31): the pose2sim demo's four real cameras looped to a
longer trial, through every stage on files (MediaPipe → strategic triangulation → OpenCap's augmenter and
joint centres → OpenSim scaling from the trial itself and IK → quality report), wall time per stage.

- ``--seconds`` lengths (default 10; the issue's 60 and 240 for the scaling figures): the demo's 100 frames a
  camera repeated to ``seconds × 60`` frames, its H.264/VP9 packets copied as they are (no re-encoding:
  OpenCV's raw stream mode, ``CAP_PROP_FORMAT = -1`` and ``VIDEOWRITER_PROP_RAW_VIDEO``), written to a
  scratch folder outside the repository (``--scratch``, kept between runs);
- the settings compared in the same run: **before** (the defaults before #31: every frame detected, one
  serial IK solve), **after** (today's defaults), and the options not made defaults;
- per length: time per trial frame and the peak resident memory of this process and its children (the
  detection and IK processes) together, sampled every 0.2 s;
- accuracy of each detection frame step on the demo itself (100 frames, the only part with a reference):
  limb joint centres against Pose2Sim's triangulation of OpenPose BODY_25B (as ``bench detection``), median
  and p90 pooled over the 12 joints and all frames, and the share of frames with all joint centres;
- joint angles: the share of the trial's frames IK gave angles for.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.detection import REFERENCE_JOINTS, bone_lengths, reference_joints_world
from anatomocap.benchmarks.memory import PeakRss
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.core.cores import usable_cores
from anatomocap.core.detection import DEFAULT_FRAME_STEP
from anatomocap.core.errors import InvalidVideo
from anatomocap.core.joint_centres import JOINT_CENTRE_NAMES
from anatomocap.core.kinematics import Subject
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.trc import read_trc
from anatomocap.io.video import probe_video
from anatomocap.pipeline.detect import DetectorSpec, detect_files, start_detection_server

#: The demo's subject (Pose2Sim's Config.toml for this trial: 1.72 m, 70 kg).
SUBJECT = Subject(1.72, 70.0)
#: The issue's scratch folder for the looped trials, outside the repository.
DEFAULT_SCRATCH = Path(tempfile.gettempdir()) / "anatomocap-whole-trial"
STAGES = ("detect", "triangulate", "augment", "kinematics", "report")


@dataclass(frozen=True)
class Setting:
    """One way of running the trial: ``frame_step`` of detection (``DetectorSpec.frame_step``) and IK's
    ``ik_workers`` (``run_kinematics``)."""

    name: str
    frame_step: int
    ik_workers: int

    def describe(self) -> str:
        detect = "every frame" if self.frame_step == 1 else f"every {self.frame_step} frames"
        ik = "serial IK" if self.ik_workers == 1 else f"IK in {self.ik_workers} chunks"
        return f"{self.name} ({detect}, {ik})"


def settings() -> list[Setting]:
    """before, after, and the option not made a default (IK in chunks on every core)."""
    after = Setting("after", DEFAULT_FRAME_STEP, 1)
    out = [Setting("before", 1, 1), after]
    if usable_cores() > 1:
        out.append(Setting("after + chunked IK (option)", after.frame_step, usable_cores()))
    return out


#: The MP4 sample entry of each codec FFmpeg names by another FourCC.
MP4_TAGS = {"h264": "avc1", "VP90": "vp09"}


def _packets(video: Path) -> tuple[list[np.ndarray], int, float, tuple[int, int]]:
    """The encoded packets of a video in decoding order, its MP4 FourCC, rate and size."""
    capture = cv2.VideoCapture(str(video), cv2.CAP_FFMPEG)
    capture.set(cv2.CAP_PROP_FORMAT, -1)
    codec = int(capture.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode("ascii", errors="replace")
    fourcc = cv2.VideoWriter_fourcc(*MP4_TAGS.get(codec, codec))
    rate = float(capture.get(cv2.CAP_PROP_FPS))
    size = (int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    packets = []
    while capture.grab():
        ok, packet = capture.retrieve()
        if ok:
            packets.append(packet.copy())
    capture.release()
    return packets, fourcc, rate, size


def looped_trial(seconds: float, scratch: Path) -> Path:
    """A trial folder (``videos/``, ``calibration/``) of the demo looped to ``seconds`` at 60 fps, made once
    in ``scratch``. Each loop starts with the demo's first (key) frame, so every copy decodes on its own.

    Raises:
        InvalidVideo: a written video does not hold the frames asked for.
    """
    demo = shared_data_dir() / "video" / "pose2sim-demo"
    folder = scratch / f"demo-{seconds:g}s"
    (folder / "videos").mkdir(parents=True, exist_ok=True)
    (folder / "calibration").mkdir(exist_ok=True)
    shutil.copyfile(demo / "calibration" / "Calib_qualisys.toml", folder / "calibration" / "Calib_qualisys.toml")
    for video in sorted((demo / "videos").glob("cam0*.mp4")):
        target = folder / "videos" / video.name
        packets, fourcc, rate, size = _packets(video)
        frames = int(round(seconds * rate))
        if target.is_file() and probe_video(target).frame_count == frames:
            continue
        writer = cv2.VideoWriter(str(target), cv2.CAP_FFMPEG, fourcc, rate, size,
                                 [cv2.VIDEOWRITER_PROP_RAW_VIDEO, 1])
        for k in range(frames):
            writer.write(packets[k % len(packets)])
        writer.release()
        if probe_video(target).frame_count != frames:
            raise InvalidVideo(f"{target}: the looped video does not hold {frames} frames", source=str(target))
    return folder


def run_trial(folder: Path, setting: Setting, out: Path) -> dict:
    """Every stage on the trial's files, as ``anatomocap process --height-m 1.72 --mass-kg 70 --kinematics``
    runs them; {stage: seconds}, ``total``, ``peak_mib`` and ``angles_share``."""
    from anatomocap.io.report_files import write_report_json
    from anatomocap.pipeline.augment import augment_files
    from anatomocap.pipeline.kinematics.run import run_kinematics, write_kinematics
    from anatomocap.pipeline.triangulate import triangulate_files

    calibration = folder / "calibration" / "Calib_qualisys.toml"
    videos = sorted((folder / "videos").glob("*.mp4"))
    seconds: dict[str, float] = {}
    with PeakRss(os.getpid(), 0.2, tree=True) as memory:
        started = time.perf_counter()
        detect_files(calibration, videos, DetectorSpec("mediapipe", frame_step=setting.frame_step),
                     out / "detections.npz", workers=usable_cores())
        seconds["detect"] = time.perf_counter() - started
        mark = time.perf_counter()
        _, quality = triangulate_files(calibration, out / "detections.npz", out / "markers.trc")
        seconds["triangulate"] = time.perf_counter() - mark
        mark = time.perf_counter()
        augment_files(out / "markers.trc", out / "markers-augmented.trc", height_m=SUBJECT.height_m,
                      mass_kg=SUBJECT.mass_kg, joint_centres_path=out / "joint-centres.trc")
        seconds["augment"] = time.perf_counter() - mark
        mark = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="anatomocap-kinematics-") as scratch:
            result = run_kinematics(read_trc(out / "markers-augmented.trc"), SUBJECT, work=Path(scratch),
                                    ik_workers=setting.ik_workers)
            write_kinematics(result, out / "kinematics")
        seconds["kinematics"] = time.perf_counter() - mark
        mark = time.perf_counter()
        write_report_json(quality, out / "quality.json")
        seconds["report"] = time.perf_counter() - mark
        seconds["total"] = time.perf_counter() - started
    angles = np.array(list(result.summary["angles_deg"].values()), dtype=float)
    frames = probe_video(videos[0]).frame_count
    return {**seconds, "peak_mib": memory.peak_bytes / (1 << 20), "frames": frames,
            "angles_share": float(np.isfinite(angles).all(axis=0).sum() / frames)}


def demo_accuracy(frame_step: int) -> dict:
    """Limb joint centres of the demo (100 frames) with this detection frame step against Pose2Sim's
    triangulation: pooled median and p90 (mm), the share of frames with all 12 joint centres, and the least
    steady bone (its length's coefficient of variation; ``tests/pipeline/test_detect_real_video.py`` asks
    < 10 %)."""
    from anatomocap.pipeline.joint_centres import joint_centres_files
    from anatomocap.pipeline.triangulate import triangulate_files

    demo = shared_data_dir() / "video" / "pose2sim-demo"
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        started = time.perf_counter()
        detect_files(calibration, sorted((demo / "videos").glob("cam0*.mp4")),
                     DetectorSpec("mediapipe", frame_step=frame_step), out / "d.npz", workers=usable_cores())
        detect_s = time.perf_counter() - started
        triangulate_files(calibration, out / "d.npz", out / "m.trc")
        centres: Trajectories = joint_centres_files(out / "m.trc", out / "jc.trc")
    reference = reference_joints_world(demo / "reference" / "pose2sim-body25b-triangulated.trc",
                                       [REFERENCE_JOINTS[n] for n in JOINT_CENTRE_NAMES])
    distance_mm = np.linalg.norm(centres.select(JOINT_CENTRE_NAMES).points - reference, axis=2) * 1000
    bone, (_, cv) = max(bone_lengths(centres).items(), key=lambda item: item[1][1])
    return {"median_mm": float(np.nanmedian(distance_mm)), "p90_mm": float(np.nanpercentile(distance_mm, 90)),
            "complete": float(np.isfinite(centres.points).all(axis=(1, 2)).mean()), "bone": bone, "bone_cv": cv,
            "detect_s": detect_s}


def frame_costs(video: Path) -> dict[str, float]:
    """Where a camera-frame's time goes, CPU ms per frame of ``video`` in this process (one thread): decoding
    alone (``grab``), decoding and converting to RGB (what the detector is handed), MediaPipe Pose on the
    converted frames alone."""
    from anatomocap.io.video import read_frames

    info = probe_video(video)
    capture = cv2.VideoCapture(str(video), cv2.CAP_FFMPEG)
    started = time.process_time()
    while capture.grab():
        pass
    grab_ms = (time.process_time() - started) / info.frame_count * 1e3
    capture.release()
    started = time.process_time()
    frames = [frame for _, batch in read_frames(info) for frame in batch]
    decode_ms = (time.process_time() - started) / info.frame_count * 1e3
    detector = DetectorSpec("mediapipe").build()
    started = time.process_time()
    detector.detect(frames)
    detect_ms = (time.process_time() - started) / info.frame_count * 1e3
    detector.close()
    return {"decode only (grab)": grab_ms, "decode + RGB": decode_ms, "MediaPipe Pose": detect_ms}


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def run(lengths_s: list[float], steps: list[int], scratch: Path, record: bool, compare_s: float | None = None) -> str:
    """Every setting at ``compare_s`` (default: 60 s when measured, else the first length; 0: none), the new
    defaults at the other lengths."""
    compare_s = compare_s if compare_s is not None else (60.0 if 60.0 in lengths_s else lengths_s[0])
    start_detection_server()   # as a worker does when it starts: the stages are timed, not the fork server
    load_start = _load()
    demo_videos = sorted((shared_data_dir() / "video" / "pose2sim-demo" / "videos").glob("cam0*.mp4"))
    costs = {video.name: frame_costs(video) for video in demo_videos[:2]}
    print(costs, flush=True)
    accuracy = {step: demo_accuracy(step) for step in steps}
    for step, figures in accuracy.items():
        print(f"frame step {step}: {figures}", flush=True)
    trials = {seconds: looped_trial(seconds, scratch) for seconds in lengths_s}
    rows: list[tuple[float, Setting, dict, str]] = []
    for seconds, folder in trials.items():
        for setting in settings() if seconds == compare_s else settings()[1:2]:
            with tempfile.TemporaryDirectory() as out:
                figures = run_trial(folder, setting, Path(out))
            rows.append((seconds, setting, figures, _load()))
            print(seconds, setting.describe(), {k: round(v, 2) for k, v in figures.items()}, rows[-1][3], flush=True)
    text = section(rows, accuracy, costs, load_start)
    print(text)
    if record:
        record_section("whole-trial", text)
    return text


def section(rows: list[tuple[float, Setting, dict, str]], accuracy: dict[int, dict],
            costs: dict[str, dict[str, float]], load_start: str) -> str:
    lines = [
        "## A whole trial at the speed of the capture (pose2sim demo looped; #31)",
        "",
        f"`python -m anatomocap.benchmarks.whole_trial --record` on {machine_description()}, {today()}; load "
        f"average {load_start} at the start (a machine shared with other engineers: the figures are that "
        "minute's). The demo's four real cameras (60 fps, 1080/1088×1920, cam02 VP9) looped to the trial's "
        "length, the encoded packets copied (no re-encoding); every stage on files as `anatomocap process "
        "--height-m 1.72 --mass-kg 70 --kinematics` runs them (the detection processes' fork server started "
        "before, as a worker starts it); no static trial, so the model is scaled from the trial itself (IK "
        "runs twice: the unplaced markers, then the placed ones). Peak memory: this process and its children "
        "(detection, IK) together, sampled every 0.2 s.",
        "",
        "| trial | setting | " + " | ".join(STAGES) + " | total | × real time | ms per frame | peak memory | "
        "frames with angles | load after |",
        "|---|---|" + "---|" * len(STAGES) + "---|---|---|---|---|---|",
    ]
    for seconds, setting, figures, load in rows:
        lines.append(f"| {seconds:g} s ({figures['frames']} frames × 4) | {setting.describe()} | "
                     + " | ".join(f"{figures[s]:.1f} s" for s in STAGES)
                     + f" | **{figures['total']:.1f} s** | {figures['total'] / seconds:.2f} | "
                     f"{figures['total'] / figures['frames'] * 1e3:.1f} | {figures['peak_mib']:,.0f} MiB | "
                     f"{figures['angles_share']:.1%} | {load} |")
    names = list(next(iter(costs.values())))
    lines += [
        "",
        "Where a camera-frame's time goes (CPU ms per frame, one thread of this process, the demo's 100 frames):",
        "",
        "| video | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
        *(f"| {video} | " + " | ".join(f"{c[n]:.1f}" for n in names) + " |" for video, c in costs.items()),
        "",
        "Detection frame step on the demo itself (100 frames, MediaPipe, strategic triangulation): limb joint "
        "centres against Pose2Sim's triangulation of OpenPose BODY_25B, pooled over the 12 joints and all "
        "frames (limits: median ≤ 50 mm, p90 ≤ 95 mm), and the least steady bone (limit: its length's "
        "coefficient of variation < 10 %):",
        "",
        "| frame step | median mm | p90 mm | frames with all joint centres | least steady bone | detection of "
        "the 100 frames |",
        "|---|---|---|---|---|---|",
        *(f"| {step} | {a['median_mm']:.1f} | {a['p90_mm']:.1f} | {a['complete']:.0%} | {a['bone']} "
          f"{a['bone_cv']:.1%} | {a['detect_s']:.1f} s |" for step, a in accuracy.items()),
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, nargs="+", default=[10.0],
                        help="trial lengths, s (every setting at 60 s, or the first; the others the new defaults)")
    parser.add_argument("--steps", type=int, nargs="*", default=[1, 2, 3, 4],
                        help="detection frame steps whose accuracy is measured on the demo")
    parser.add_argument("--scratch", type=Path, default=DEFAULT_SCRATCH,
                        help="where the looped trials are written (outside the repository)")
    parser.add_argument("--compare-at", type=float, help="the length every setting runs at (default: 60 when "
                        "measured, else the first; 0: none, only the new defaults)")
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    args = parser.parse_args()
    run(args.seconds, args.steps, args.scratch, args.record, args.compare_at)


if __name__ == "__main__":
    main()
