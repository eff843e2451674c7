"""The agent's own settings file (TOML), separate from the service's settings::

    server_url = "http://lab-server:8000"      # the service; the API is under /api/v1
    api_token = "…"                            # a personal API token of a user of the rig's lab
    rig_id = 3
    name = "ring-pc"                           # the agent's name on the server (default: the host name)
    frame_rate = 50.0                          # Hz, the trigger's rate
    exposure_us = 2000                         # optional; set on OpenCV cameras
    spool_dir = "/var/spool/anatomocap"        # relative paths are relative to the settings file
    spool_max_bytes = 50_000_000_000           # recording stops (status spool-full) before the spool passes it

    [[cameras]]
    name = "cam01"                             # as in the rig and its calibration
    device = 0                                 # an OpenCV device index, or:
    # source = "videos/cam01.mp4"              # a video replayed as if it were the camera
    # drop_frames = [[40, 45]]                 # (file sources) frames 40..44 never arrive: a faulty camera

The file holds a secret: keep it readable by the agent's user only.
"""

from __future__ import annotations

import socket
import tomllib
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, SecretStr, ValidationError, model_validator

from anatomocap.agent.errors import InvalidAgentSettings

CameraName = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]


class CameraSettings(BaseModel):
    """One camera: an OpenCV ``device`` index, or a video ``source`` file replayed as a triggered camera."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: CameraName
    device: int | None = Field(None, ge=0)
    source: Path | None = None
    drop_frames: list[tuple[int, int]] = Field(
        default_factory=list, description="File sources: [first, end) frame ranges the camera drops.")

    @model_validator(mode="after")
    def _one_source(self) -> CameraSettings:
        if (self.device is None) == (self.source is None):
            raise ValueError(f"camera {self.name}: give exactly one of device (OpenCV index) and source (file)")
        if self.drop_frames and self.source is None:
            raise ValueError(f"camera {self.name}: drop_frames applies to file sources only")
        return self

    def describe(self) -> str:
        return f"device {self.device}" if self.device is not None else str(self.source)


class AgentSettings(BaseModel):
    """Everything the agent needs; times in seconds, sizes in bytes."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    server_url: str = Field(pattern=r"^https?://")
    api_token: SecretStr
    rig_id: int
    name: str = Field(default_factory=socket.gethostname, min_length=1, max_length=120)
    cameras: list[CameraSettings] = Field(min_length=1, max_length=64)
    frame_rate: float = Field(gt=0, le=1000)
    exposure_us: float | None = Field(None, gt=0)
    spool_dir: Path
    spool_max_bytes: int = Field(50 << 30, gt=0)
    segment_frames: int = Field(100, ge=1, description="Frames per spooled segment of each camera.")
    jpeg_quality: int = Field(90, ge=1, le=100)
    sync_tolerance_s: float = Field(0.001, ge=0, description="Largest timestamp skew between cameras at the "
                                                              "same trigger index.")
    realtime: bool = Field(False, description="File sources: deliver frames at frame_rate, as cameras do.")
    upload_chunk_bytes: int = Field(8 << 20, ge=1024)
    heartbeat_s: float = Field(5.0, gt=0)
    poll_wait_s: float = Field(25.0, ge=0, le=60)
    retry_initial_s: float = Field(0.5, gt=0)
    retry_max_s: float = Field(30.0, gt=0)
    request_timeout_s: float = Field(60.0, gt=0)

    @model_validator(mode="after")
    def _unique_cameras(self) -> AgentSettings:
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"camera names repeat: {names}")
        return self

    @property
    def api_url(self) -> str:
        return self.server_url.rstrip("/") + "/api/v1"


def load_settings(path: str | Path) -> AgentSettings:
    """Read and check a settings file; relative paths in it are relative to its folder.

    Raises:
        InvalidAgentSettings: missing or unreadable file, bad TOML, a missing or wrong field (named).
    """
    path = Path(path)
    try:
        values = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidAgentSettings(f"{path}: cannot read the settings file ({exc})", path=str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidAgentSettings(f"{path}: not TOML ({exc})", path=str(path)) from None
    base = path.resolve().parent
    if "spool_dir" in values:
        values["spool_dir"] = base / Path(values["spool_dir"]).expanduser()
    for camera in values.get("cameras", []):
        if isinstance(camera, dict) and "source" in camera:
            camera["source"] = base / Path(camera["source"]).expanduser()
    try:
        return AgentSettings(**values)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "settings"
        raise InvalidAgentSettings(f"{path}: {where}: {first['msg']}", path=str(path), field=where,
                                   errors=len(exc.errors())) from None
