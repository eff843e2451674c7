"""A SIMULATED marker-based trial on disk, as a lab would hand it to ``anatomocap dataset build``: a calibration
TOML of virtual cameras fitted around the real RRIS walking recording, one MJPEG video per camera rendered
from that recording (capsule body, drawn marker blobs), and the recording itself (read from ../shared/data,
never copied). Video frame k is exposed at mocap sample ``first + k·step`` (zero delay and exposure)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from anatomocap.core.camera import Rig
from anatomocap.io.calibration_toml import write_calibration_toml
from tests.core.dataset.scenes import WALKING, render_views, rig_for, walking, write_video


@dataclass(frozen=True)
class TrialFolder:
    calibration: Path
    mocap: Path
    videos: list[Path]
    rig: Rig
    frames: list[int]          # mocap sample of each video frame
    frame_rate: float
    time_offset_s: float

    def build_args(self, output: Path) -> list[str]:
        """``anatomocap dataset build`` arguments for this trial."""
        return ["dataset", "build", str(output), *map(str, self.videos), "--calibration", str(self.calibration),
                "--mocap", str(self.mocap), "--frame-rate", str(self.frame_rate), "--time-offset-s",
                repr(self.time_offset_s), "--simulated", "--trial", "walk"]


def make_trial(folder: Path, shared_data: Path, *, first: int = 300, step: int = 10, count: int = 4,
               n_cameras: int = 3, size_px=(320, 240), focal_px: float = 260.0, margin_px: float = 10.0,
               distortion=(-0.05, 0.01, 0.0, 0.0, 0.0)) -> TrialFolder:
    markers, physical = walking(shared_data)
    frames = [first + step * k for k in range(count)]
    rig = rig_for(markers, frames, n_cameras=n_cameras, size_px=size_px, focal_px=focal_px, margin_px=margin_px,
                  distortion=distortion)
    folder.mkdir(parents=True, exist_ok=True)
    calibration = folder / "calibration.toml"
    write_calibration_toml(rig, calibration)
    rate = 200.0 / step
    videos = [write_video(folder / f"{camera.name}.avi", render_views(camera, markers, physical, frames, seed=i), rate)
              for i, camera in enumerate(rig)]
    return TrialFolder(calibration, shared_data / WALKING, videos, rig, frames, rate,
                       float(markers.time_s[first]))
