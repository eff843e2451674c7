"""Throughput of the capture agent (not a test): 8 simulated 1920×1200 cameras at 50 fps on this machine.

The simulated cameras replay real frames (the pose2sim-demo videos, resized to 1920×1200 and held in
memory, so that decoding costs nothing and JPEG sizes are those of real images) with trigger indices and
timestamps as ``FileSource`` makes them. Measured in one run, in order:

- baselines: writing the same frames to disk raw (uncompressed, 6.9 MB each) and writing their JPEG chunks
  without encoding (what the spool's disk writes cost alone);
- JPEG encoding alone, on the agent's thread pool;
- spooling (``recorder.record``: read, encode, write segments, finish with the sync report and checksums),
  unpaced, with 1, 2, 4 and 8 cameras: where it saturates;
- 8 cameras paced at 50 fps (the real load): frame sets per second reached, against the 50 needed;
- uploading the spooled trial (``CaptureAgent.deliver_backlog``: resumable chunks, checksum confirmation)
  to the embedded service (``anatomocap serve``, SQLite) on loopback.

Prints the figures; ``--record`` writes them into docs/benchmarks.md (section ``agent``).

    python -m anatomocap.benchmarks.agent [--frames 100] [--record]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from collections.abc import Iterable
from pathlib import Path

import cv2
import httpx
import numpy as np

from anatomocap.agent import avi
from anatomocap.agent.recorder import encode_jpeg, record
from anatomocap.agent.runner import CaptureAgent
from anatomocap.agent.settings import AgentSettings, CameraSettings
from anatomocap.agent.sources import Frame
from anatomocap.agent.spool import Spool
from anatomocap.benchmarks.api_load import _healthy, _start_server, _wait
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.db.base import utcnow
from anatomocap.db.enums import Role, TrialKind
from anatomocap.db.migrate import upgrade_database
from anatomocap.db.models import Trial
from anatomocap.db.session import Database
from anatomocap.services import trials
from anatomocap.services.auth import Passwords
from anatomocap.services.common import Actor
from anatomocap.services.example import create_example
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings

WIDTH_PX, HEIGHT_PX = 1920, 1200
FRAME_RATE = 50.0
N_CAMERAS = 8
JPEG_QUALITY = 90
VIDEOS = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "video" / "pose2sim-demo" / "videos"


class MemoryCamera:
    """A simulated triggered camera: ``frames`` cycled, frame k at ``t0 + k / frame_rate``; ``paced``
    delivers each no earlier than its timestamp (as a camera does), else as fast as asked."""

    def __init__(self, name: str, frames: list[np.ndarray], frame_rate: float, n_frames: int, paced: bool,
                 offset: int = 0) -> None:
        self.name, self.frames, self.frame_rate = name, frames, frame_rate
        self.n_frames, self.paced, self.offset = n_frames, paced, offset
        self._next, self._t0 = 0, 0.0

    def open(self, t0_s: float) -> None:
        self._next, self._t0 = 0, t0_s

    def read(self) -> Frame | None:
        if self._next >= self.n_frames:
            return None
        index = self._next
        self._next += 1
        stamp = self._t0 + index / self.frame_rate
        if self.paced and (delay := stamp - time.time()) > 0:
            time.sleep(delay)
        return Frame(index, stamp, self.frames[(index + self.offset) % len(self.frames)])

    def close(self) -> None:
        pass


def load_frames(videos: Path, per_video: int) -> list[np.ndarray]:
    """The first ``per_video`` frames of each demo video, resized to 1920×1200 (H, W, 3) uint8."""
    frames = []
    for path in sorted(videos.glob("cam0*.mp4")):
        capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        for _ in range(per_video):
            ok, image = capture.read()
            if not ok:
                break
            frames.append(np.ascontiguousarray(cv2.resize(image, (WIDTH_PX, HEIGHT_PX))))
        capture.release()
    if not frames:
        raise SystemExit(f"no demo videos in {videos} (set --videos)")
    return frames


def _write_rate(folder: Path, blobs: Iterable[bytes | memoryview]) -> float:
    """Seconds to write ``blobs`` into one file and fsync it."""
    started = time.perf_counter()
    with open(folder / "baseline.bin", "wb") as handle:
        for blob in blobs:
            handle.write(blob)
        handle.flush()
        os.fsync(handle.fileno())
    elapsed = time.perf_counter() - started
    (folder / "baseline.bin").unlink()
    return elapsed


def _spool_run(frames, folder: Path, n_cameras: int, n_sets: int, paced: bool, trial_id: int) -> tuple[float, dict]:
    cameras = [MemoryCamera(f"cam{c + 1:02d}", frames, FRAME_RATE, n_sets, paced, offset=3 * c)
               for c in range(n_cameras)]
    spool = Spool(folder, 1 << 40)
    t0 = time.time() + 0.05
    for camera in cameras:
        camera.open(t0)
    started = time.perf_counter()
    manifest = record(cameras, spool, trial_id, frame_rate=FRAME_RATE, segment_frames=50,
                      jpeg_quality=JPEG_QUALITY, tolerance_s=0.001, process=False, t0_s=t0,
                      stop=threading.Event())
    return time.perf_counter() - started, manifest


def _prepare_service(data_dir: Path, camera_names_out: list[str]) -> tuple[str, str, int, int]:
    """A fresh embedded database with the SIMULATED example rig (8 cameras) and an empty trial on it;
    (admin, password, rig id, trial id). The example is not processed (no worker load meanwhile)."""
    settings = Settings(data_dir=data_dir)
    upgrade_database(settings.database_url)
    database = Database.from_settings(settings)
    passwords = Passwords(settings.argon2_time_cost, settings.argon2_memory_kib, settings.argon2_parallelism)
    try:
        with tempfile.TemporaryDirectory() as scratch, database.sessions() as db:
            example = create_example(db, LocalStorage(settings.storage_dir), passwords, Path(scratch), utcnow())
            trial = db.get_one(Trial, example.trial_id)
            actor = Actor(user_id=example.job.created_by_id, role=Role.admin, lab_id=None)
            rig_id = trial.calibration.rig_id
            camera_names_out += [c["name"] for c in trial.calibration.cameras]
            target = trials.create_trial(db, actor, session_id=trial.session_id, rig_id=rig_id,
                                         kind=TrialKind.dynamic, name="agent throughput", frame_rate=FRAME_RATE,
                                         notes="benchmark")
    finally:
        database.dispose()
    return example.admin_username, example.admin_password, rig_id, target.id


def _upload(frames, scratch: Path, n_sets: int) -> tuple[float, int, int]:
    """Spool 8 cameras × n_sets, then time their delivery to the embedded service; (s, bytes, frames)."""
    data_dir = scratch / "service"
    names: list[str] = []
    admin, password, rig_id, trial_id = _prepare_service(data_dir, names)
    port = 8000 + os.getpid() % 1000
    server = _start_server(data_dir, port, scratch / "serve.log")
    base_url = f"http://127.0.0.1:{port}"
    try:
        _wait(lambda: _healthy(base_url), 120, "the service")
        token = httpx.post(f"{base_url}/api/v1/auth/token",
                           data={"username": admin, "password": password}).json()["access_token"]
        settings = AgentSettings(server_url=base_url, api_token=token, rig_id=rig_id, name="bench",
                                 cameras=[CameraSettings(name=n, device=i) for i, n in enumerate(names)],
                                 frame_rate=FRAME_RATE, spool_dir=scratch / "upload-spool",
                                 spool_max_bytes=1 << 40, jpeg_quality=JPEG_QUALITY)
        agent = CaptureAgent(settings, log=lambda line: None)
        cameras = [MemoryCamera(n, frames, FRAME_RATE, n_sets, False, offset=3 * c) for c, n in enumerate(names)]
        for camera in cameras:
            camera.open(time.time())
        record(cameras, agent.spool, trial_id, frame_rate=FRAME_RATE, segment_frames=50,
               jpeg_quality=JPEG_QUALITY, tolerance_s=0.001, process=False, t0_s=time.time(),
               stop=threading.Event())
        size = agent.spool.rescan()
        agent.connect()
        started = time.perf_counter()
        delivered = agent.deliver_backlog()
        elapsed = time.perf_counter() - started
        agent.client.close()
        assert [m["trial_id"] for m in delivered] == [trial_id]
        return elapsed, size, n_sets * len(names)
    finally:
        server.terminate()
        server.wait(timeout=60)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=100, help="Frame sets per measurement (default 100).")
    parser.add_argument("--videos", type=Path, default=VIDEOS, help="Folder of the demo videos.")
    parser.add_argument("--repeats", type=int, default=2, help="Runs of the unpaced rows; the best is kept.")
    parser.add_argument("--record", action="store_true", help="Write the figures into docs/benchmarks.md.")
    args = parser.parse_args(argv)
    n_sets = args.frames
    frames = load_frames(args.videos, 6)
    load_before = os.getloadavg()[0]
    needed = N_CAMERAS * FRAME_RATE
    rows: list[tuple[str, str, str]] = []
    with tempfile.TemporaryDirectory(prefix="agent-bench-", dir=os.environ.get("TMPDIR")) as scratch_name:
        scratch = Path(scratch_name)
        n_frames = N_CAMERAS * n_sets
        raw_s = _write_rate(scratch, (frames[i % len(frames)].data for i in range(n_frames)))
        serial_encode_s = float("inf")
        for _ in range(args.repeats):
            started = time.perf_counter()
            jpegs = [encode_jpeg(frames[i % len(frames)], JPEG_QUALITY) for i in range(n_frames)]
            serial_encode_s = min(serial_encode_s, time.perf_counter() - started)
        chunks = [avi.frame_chunk(j) for j in jpegs]
        jpeg_write_s = _write_rate(scratch, chunks)
        mean_jpeg = sum(map(len, jpegs)) / len(jpegs)
        rows.append(("baseline: raw frames written (6.9 MB each)", f"{n_frames / raw_s:.0f}",
                     f"{n_frames * WIDTH_PX * HEIGHT_PX * 3 / raw_s / 1e6:.0f} MB/s"))
        rows.append(("baseline: JPEG chunks written, no encoding", f"{n_frames / jpeg_write_s:.0f}",
                     f"{sum(map(len, chunks)) / jpeg_write_s / 1e6:.0f} MB/s, {mean_jpeg / 1e3:.0f} kB/frame"))
        rows.append(("JPEG encoding alone, one thread", f"{n_frames / serial_encode_s:.0f}",
                     f"{1000 * serial_encode_s / n_frames:.1f} ms/frame"))
        saturation = {}
        for n_cameras in (1, 2, 4, 8):
            elapsed = min(_spool_run(frames, scratch / f"spool-{n_cameras}-{r}", n_cameras, n_sets, False,
                                     n_cameras)[0] for r in range(args.repeats))
            saturation[n_cameras] = n_cameras * n_sets / elapsed
            rows.append((f"spooled, unpaced, {n_cameras} camera(s)", f"{saturation[n_cameras]:.0f}",
                         f"{n_sets / elapsed:.1f} frame sets/s"))
        elapsed, manifest = _spool_run(frames, scratch / "spool-paced", N_CAMERAS, n_sets, True, 99)
        paced_sets = n_sets / elapsed
        rows.append((f"spooled, {N_CAMERAS} cameras paced at {FRAME_RATE:g} fps", f"{N_CAMERAS * paced_sets:.0f}",
                     f"{paced_sets:.1f} of {FRAME_RATE:g} frame sets/s (simulated cameras wait; real ones "
                     "would drop frames, which the sync check names)"))
        upload_s, upload_bytes, upload_frames = _upload(frames, scratch, n_sets)
        rows.append((f"uploaded to the embedded service ({N_CAMERAS} cameras)", f"{upload_frames / upload_s:.0f}",
                     f"{upload_bytes / upload_s / 1e6:.0f} MB/s"))
    best = max(saturation.values())
    cameras_at_rate = max((n for n, rate in saturation.items() if rate >= n * FRAME_RATE), default=0)
    lines = [f"Agent throughput, {N_CAMERAS} simulated {WIDTH_PX}×{HEIGHT_PX} cameras at {FRAME_RATE:g} fps "
             f"(needs {needed:.0f} frames/s); {n_sets} frame sets per row, JPEG quality {JPEG_QUALITY}.",
             f"Machine: {machine_description()}; {today()}; load average {load_before:.1f} before, "
             f"{os.getloadavg()[0]:.1f} after (the machine is shared: rows are the best of {args.repeats} runs "
             "where marked unpaced or alone).", "",
             "| measurement | frames/s | notes |", "|---|---|---|"]
    lines += [f"| {name} | {rate} | {note} |" for name, rate, note in rows]
    lines += ["", f"Saturation: spooling tops out at {best:.0f} frames/s ({100 * best / needed:.0f} % of the "
              f"{needed:.0f} needed), set by JPEG encoding (the disk takes the encoded stream "
              f"{n_frames / jpeg_write_s / best:.0f}× faster); at {FRAME_RATE:g} fps this machine keeps up with "
              f"{cameras_at_rate} camera(s) of this size. Uploading runs at {upload_frames / upload_s:.0f} frames/s "
              "after the recording, from the spool."]
    text = "\n".join(lines)
    print(text)
    if args.record:
        record_section("agent", "## Capture agent throughput\n\n" + text)


if __name__ == "__main__":
    main()
