"""Shared pieces of the agent tests: the real pose2sim-demo videos as file sources, agent settings files,
and reference encodings of the videos to compare deliveries with."""

from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path

import cv2
import tomli_w

from anatomocap.agent import avi
from anatomocap.agent.recorder import encode_jpeg

VIDEOS = "video/pose2sim-demo/videos"
#: The rig's camera names (as in the demo's calibration) and their videos.
CAMERAS = {"cam_01": "cam01.mp4", "cam_02": "cam02.mp4", "cam_03": "cam03.mp4", "cam_04": "cam04.mp4"}
FRAME_RATE = 60.0
N_FRAMES = 100
JPEG_QUALITY = 80


def write_settings(path: Path, shared_data: Path, *, server_url: str, token: str, rig_id: int, spool: Path,
                   cameras: dict[str, str] | None = None, extra: str = "", camera_extra: dict | None = None,
                   **values) -> Path:
    """An agent settings file replaying the demo videos (``cameras``: name → file under VIDEOS)."""
    lines = [f'server_url = "{server_url}"', f'api_token = "{token}"', f"rig_id = {rig_id}",
             'name = "test-rig-pc"', f"frame_rate = {FRAME_RATE}", f'spool_dir = "{spool}"',
             f"jpeg_quality = {JPEG_QUALITY}", "segment_frames = 30", "heartbeat_s = 0.5", "poll_wait_s = 2",
             "retry_initial_s = 0.2", "retry_max_s = 1.0", "request_timeout_s = 10"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in values.items()]
    lines.append(extra)
    for name, video in (cameras or CAMERAS).items():
        lines += ["[[cameras]]", f'name = "{name}"', f'source = "{shared_data / VIDEOS / video}"']
        lines += (camera_extra or {}).get(name, [])
    path.write_text("\n".join(lines) + "\n")
    return path


def reference_video(shared_data: Path, video: str, drop: tuple[int, int] | None = None,
                    limit: int | None = None) -> tuple[str, int]:
    """SHA-256 and frame count of the AVI the agent must deliver for one replayed video (its first ``limit``
    frames), encoded here from the decoded frames, independently of the spool."""
    capture = cv2.VideoCapture(str(shared_data / VIDEOS / video), cv2.CAP_FFMPEG)
    jpegs = []
    index = 0
    while limit is None or index < limit:
        ok, image = capture.read()
        if not ok:
            break
        if drop is None or not drop[0] <= index < drop[1]:
            jpegs.append(encode_jpeg(image, JPEG_QUALITY))
            height, width = image.shape[:2]
        index += 1
    capture.release()
    sizes = [len(j) for j in jpegs]
    data = avi.head(sizes, FRAME_RATE, width, height) + b"".join(avi.frame_chunk(j) for j in jpegs) + avi.index(sizes)
    return hashlib.sha256(data).hexdigest(), len(jpegs)


def decoded_frame_count(path: Path) -> int:
    """Frames OpenCV decodes from a video file."""
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    count = 0
    while capture.grab():
        count += 1
    capture.release()
    return count


def calibration_for_videos(calibration: Path, shared_data: Path, cameras: dict[str, str]) -> bytes:
    """The calibration TOML with each camera's image size set to that of the demo video it replays
    (``cameras``: calibration camera name → file under VIDEOS), so that the server's probe at upload
    completion accepts the delivered videos (the intrinsics are left as they are: nothing is triangulated)."""
    document = tomllib.loads(calibration.read_text())
    for table in document.values():
        if isinstance(table, dict) and table.get("name") in cameras:
            capture = cv2.VideoCapture(str(shared_data / VIDEOS / cameras[table["name"]]), cv2.CAP_FFMPEG)
            table["size"] = [int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))]
            capture.release()
    return tomli_w.dumps(document).encode()
