"""The capture agent: its state, the heartbeat, the command long poll, recording and delivery.

``CaptureAgent.run`` is the long-running agent (``anatomocap agent run``): it registers with the service,
sends its state every ``heartbeat_s`` (status, cameras, free disk, spool backlog), long-polls for start/stop
commands queued from the web UI, records on start, and delivers the spool's stopped recordings oldest first
(also those an earlier, killed agent left: a recording it was writing is closed by ``Spool.recover``).
``record_once`` is the same recording and delivery from the command line. The state is also written to
``<spool>/status.json`` at each change, and each change is logged as one line.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from anatomocap.agent.client import ServiceClient
from anatomocap.agent.delivery import deliver
from anatomocap.agent.errors import AgentError, CameraUnavailable, ServerRefused, Stopped
from anatomocap.agent.recorder import record
from anatomocap.agent.settings import AgentSettings
from anatomocap.agent.sources import FrameSource, make_source
from anatomocap.agent.spool import MANIFEST, Recording, Spool, read_json, write_json

STATUS_FILE = "status.json"
#: Starting is refused once the spool is this full.
START_LIMIT_FRACTION = 0.95


class CaptureAgent:
    """One agent for the settings; thread-safe state; ``shutdown`` (an Event) ends every loop."""

    def __init__(self, settings: AgentSettings, *, log: Callable[[str], None] = print) -> None:
        self.settings, self.log = settings, log
        self.shutdown = threading.Event()
        self.spool = Spool(settings.spool_dir, settings.spool_max_bytes)
        self.client = ServiceClient(settings, self.shutdown, on_wait=self._waiting, on_recovered=self._recovered)
        self.agent_id: int | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._recording_stop = threading.Event()
        self._recorder: threading.Thread | None = None
        self._state: dict[str, Any] = {"status": "idle", "message": "", "trial_id": None, "frames_recorded": 0}
        self._waiting_for_server = False
        self._recording_active = False
        self._spool_full = False
        self._cameras = [{"name": c.name, "source": c.describe(), "ok": True, "error": None}
                         for c in settings.cameras]

    # --- state --------------------------------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        with self._lock:
            if self._recording_active:
                status = "recording"
            elif self._waiting_for_server:
                status = "waiting-for-server"
            elif self._state["status"] in ("delivering", "error"):
                status = self._state["status"]
            elif self._spool_full and self.spool.backlog():
                status = "spool-full"
            else:
                status = "idle"
            return {**self._state, "status": status, "cameras": [dict(c) for c in self._cameras],
                    "free_disk_bytes": self.spool.free_disk_bytes(), "spool_bytes": self.spool.used_bytes(),
                    "spool_trials": self.spool.backlog()}

    def _set(self, message: str, **changes: Any) -> None:
        with self._lock:
            self._state.update(changes, message=message)
        state = self.state()
        write_json(self.spool.folder / STATUS_FILE, state)
        self.log(f"[{state['status']}] {message}")

    def _waiting(self, attempt: int, delay_s: float, reason: str) -> None:
        with self._lock:
            self._waiting_for_server = True
        self._set(f"{reason}; retry {attempt} in {delay_s:.1f} s")

    def _recovered(self) -> None:
        with self._lock:
            self._waiting_for_server = False
        self._set("server reachable again")

    # --- cameras and recording ----------------------------------------------------------------------------

    def open_sources(self, t0_s: float) -> list[FrameSource]:
        """Open every camera; the first that cannot be opened is a ``CameraUnavailable`` (all closed)."""
        sources: list[FrameSource] = []
        try:
            for camera, entry in zip(self.settings.cameras, self._cameras, strict=True):
                source = make_source(camera, self.settings)
                try:
                    source.open(t0_s)
                except CameraUnavailable as exc:
                    with self._lock:
                        entry.update(ok=False, error=exc.detail)
                    raise
                with self._lock:
                    entry.update(ok=True, error=None)
                sources.append(source)
        except CameraUnavailable:
            for source in sources:
                source.close()
            raise
        return sources

    @property
    def recording(self) -> bool:
        with self._lock:
            return self._recording_active

    def check_can_record(self, trial_id: int) -> None:
        """Raise ``AgentError`` ``spool-full`` or ``trial-already-recorded`` if a recording cannot start."""
        limit = START_LIMIT_FRACTION * self.settings.spool_max_bytes
        if self.spool.used_bytes() >= limit:
            raise AgentError(f"the spool holds {self.spool.used_bytes()} of its {self.settings.spool_max_bytes} "
                             "bytes; wait for the backlog to be delivered", problem_type="spool-full")
        if self.spool.trial_dir(trial_id).exists():
            raise AgentError(f"the spool already holds a recording of trial {trial_id}",
                             problem_type="trial-already-recorded", trial_id=trial_id)

    def record(self, trial_id: int, *, process: bool, max_frames: int | None = None) -> dict[str, Any]:
        """Record into the trial now (in this thread) until stopped; returns the stopped manifest."""
        self.check_can_record(trial_id)
        t0_s = time.time()
        sources = self.open_sources(t0_s)
        self._recording_stop.clear()
        with self._lock:
            self._recording_active = True
        self._set(f"recording trial {trial_id}", status="idle", trial_id=trial_id, frames_recorded=0)
        shown = [0]

        def progress(recording: Recording) -> None:
            frames = recording.frames_recorded
            with self._lock:
                self._state["frames_recorded"] = frames
            if frames - shown[0] >= self.settings.frame_rate:
                shown[0] = frames
                self._set(f"recording trial {trial_id}: {frames} frame sets")

        try:
            s = self.settings
            manifest = record(sources, self.spool, trial_id, frame_rate=s.frame_rate,
                              segment_frames=s.segment_frames, jpeg_quality=s.jpeg_quality,
                              tolerance_s=s.sync_tolerance_s, process=process, t0_s=t0_s,
                              stop=self._recording_stop, max_frames=max_frames, progress=progress)
        finally:
            for source in sources:
                source.close()
            with self._lock:
                self._recording_active = False
        report = manifest["sync"]
        counts = ", ".join(f"{c} {n}" for c, n in report["frame_counts"].items())
        with self._lock:
            self._spool_full = manifest["stopped_reason"] == "spool-full"
        detail = (f"the spool reached its limit of {s.spool_max_bytes} bytes" if self._spool_full
                  else manifest["stopped_reason"])
        sync = "in sync" if report["ok"] else "NOT in sync: " + "; ".join(report["problems"])
        self._set(f"trial {trial_id} stopped ({detail}): frames {counts}; {sync}",
                  frames_recorded=min(report["frame_counts"].values(), default=0))
        self._wake.set()
        return manifest

    def stop_recording(self) -> None:
        self._recording_stop.set()

    # --- delivery -----------------------------------------------------------------------------------------

    def connect(self) -> int:
        """Register with the service (retried while it is unreachable); the agent's id."""
        agent = self.client.register(self.state())
        self.agent_id = agent["id"]
        self._set(f"registered as agent {agent['id']} ({self.settings.name!r}) of rig {self.settings.rig_id}")
        return self.agent_id

    def deliver_backlog(self) -> list[dict[str, Any]]:
        """Deliver every stopped recording in the spool, oldest first (closing any a killed agent left open,
        except the one being recorded now)."""
        delivered = []
        last = [0.0]
        for folder in self.spool.trials():
            manifest = read_json(folder / MANIFEST)
            if manifest["state"] == "recording":
                if self._recorder is not None and self._recorder.is_alive():
                    continue
                manifest = self.spool.recover(folder)
                self._set(f"trial {manifest['trial_id']}: closed the recording an interrupted agent left "
                          f"({min(manifest['sync']['frame_counts'].values(), default=0)} frame sets kept)")
            trial_id = manifest["trial_id"]
            self._set(f"delivering trial {trial_id}", status="delivering", trial_id=trial_id)

            def progress(camera: str, offset: int, size: int, trial_id: int = trial_id) -> None:
                now = time.monotonic()
                if now - last[0] >= 1.0 or offset == size:
                    last[0] = now
                    self._set(f"delivering trial {trial_id}: {camera} {offset} of {size} bytes",
                              status="delivering")

            done = deliver(self.client, self.spool, folder, self.agent_id, progress)
            job = f", processing job {done['job_id']}" if done["job_id"] is not None else ""
            self._set(f"trial {trial_id} delivered: one video per camera, checksums confirmed{job}",
                      status="idle")
            delivered.append(done)
        with self._lock:
            if not self.spool.backlog():
                self._spool_full = False
        return delivered

    # --- the long-running agent ---------------------------------------------------------------------------

    def _heartbeat_loop(self) -> None:
        missed = 0
        while not self.shutdown.wait(self.settings.heartbeat_s):
            try:
                self.client.send_state(self.agent_id, self.state())
            except Exception as exc:  # noqa: BLE001 - a missed heartbeat is only logged; the next one follows
                missed += 1
                if missed == 1:
                    self.log(f"heartbeat not sent ({type(exc).__name__}: {exc}); "
                             f"trying every {self.settings.heartbeat_s} s")
            else:
                if missed:
                    self.log(f"heartbeat sent again after {missed} missed")
                missed = 0

    def _delivery_loop(self) -> None:
        while not self.shutdown.is_set():
            self._wake.wait(self.settings.heartbeat_s)
            self._wake.clear()
            try:
                self.deliver_backlog()
            except Stopped:
                return
            except AgentError as exc:
                self._set(f"delivery failed: [{exc.type}] {exc.detail}; retried later", status="error")
                self.shutdown.wait(self.settings.retry_max_s)

    def _start(self, command: dict[str, Any]) -> tuple[str, str, dict[str, Any] | None]:
        trial_id, process = command["params"]["trial_id"], command["params"].get("process", False)
        if self._recorder is not None and self._recorder.is_alive():
            return "failed", f"already recording trial {self._state['trial_id']}", {"type": "already-recording"}
        try:
            self.check_can_record(trial_id)
            for source in self.open_sources(time.time()):  # the cameras are checked now, to answer
                source.close()
        except AgentError as exc:
            self._set(f"cannot start trial {trial_id}: {exc.detail}", status="error")
            return "failed", exc.detail, exc.to_problem()

        def run() -> None:
            try:
                self.record(trial_id, process=process)
            except AgentError as exc:
                self._set(f"recording of trial {trial_id} failed: [{exc.type}] {exc.detail}", status="error")

        self._recorder = threading.Thread(target=run, name=f"record-{trial_id}", daemon=True)
        self._recorder.start()
        return "done", f"recording trial {trial_id}", None

    def _handle(self, command: dict[str, Any]) -> None:
        if command["action"] == "start":
            status, detail, problem = self._start(command)
        else:
            recording = self._recorder is not None and self._recorder.is_alive()
            self.stop_recording()
            status, detail, problem = "done", ("stopping" if recording else "was not recording"), None
            if recording:
                self._recorder.join()
                detail = self._state["message"]
        self.client.finish_command(self.agent_id, command["id"], status, detail, problem)

    def run(self) -> None:
        """Until ``shutdown``: register, then heartbeat, deliver and obey commands."""
        self.connect()
        threads = [threading.Thread(target=self._heartbeat_loop, name="heartbeat", daemon=True),
                   threading.Thread(target=self._delivery_loop, name="delivery", daemon=True)]
        for thread in threads:
            thread.start()
        self._wake.set()
        try:
            while not self.shutdown.is_set():
                try:
                    command = self.client.next_command(self.agent_id)
                except Stopped:
                    break
                if command is not None:
                    self._set(f"command {command['id']}: {command['action']} {command['params']}")
                    self._handle(command)
        except ServerRefused as exc:
            self._set(f"the server refused the agent: [{exc.type}] {exc.detail}", status="error")
            raise
        finally:
            self.stop_recording()
            self.shutdown.set()
            if self._recorder is not None:
                self._recorder.join()
            for thread in threads:
                thread.join(timeout=5)
            self.client.close()
