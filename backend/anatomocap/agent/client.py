"""The agent's HTTP client of the service (httpx), with retries.

Transport errors (server down, connection cut), 5xx answers and ``upload-busy`` are retried with
exponential backoff (``retry_initial_s`` doubling to ``retry_max_s``) until they succeed or the agent stops;
each wait is reported to ``on_wait(attempt, delay_s, reason)`` and the first success after it to
``on_recovered()``. Any other problem is a ``ServerRefused`` with the server's problem ``type``, ``status``
and ``detail``: retrying would not fix a wrong token or another lab's rig.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import httpx

from anatomocap import __version__
from anatomocap.agent.errors import ServerRefused, Stopped
from anatomocap.agent.settings import AgentSettings

_RETRIED_PROBLEMS = frozenset({"upload-busy"})


def _problem(response: httpx.Response) -> dict[str, Any]:
    try:
        body = response.json()
    except ValueError:
        body = None
    if isinstance(body, dict) and "type" in body:
        return body
    return {"type": f"http-{response.status_code}", "detail": response.text[:500] or response.reason_phrase}


class ServiceClient:
    """The service's REST API as the agent uses it."""

    def __init__(self, settings: AgentSettings, stop: threading.Event, *,
                 on_wait: Callable[[int, float, str], None] = lambda attempt, delay, reason: None,
                 on_recovered: Callable[[], None] = lambda: None) -> None:
        self.settings, self.stop = settings, stop
        self.on_wait, self.on_recovered = on_wait, on_recovered
        self._http = httpx.Client(base_url=settings.api_url, timeout=settings.request_timeout_s,
                                  headers={"Authorization": f"Bearer {settings.api_token.get_secret_value()}",
                                           "User-Agent": f"anatomocap-agent/{__version__}"})

    def close(self) -> None:
        self._http.close()

    def request(self, method: str, path: str, *, ok: tuple[int, ...] = (200,), retry: bool = True,
                timeout_s: float | None = None, **kwargs: Any) -> httpx.Response:
        """Send until an answer in ``ok`` (returned) or a refusal (``ServerRefused``); ``retry`` False: one
        try, a transport error is raised as it is."""
        attempt = 0
        while True:
            try:
                response = self._http.request(method, path, timeout=timeout_s or self.settings.request_timeout_s,
                                              **kwargs)
            except httpx.TransportError as exc:
                if not retry:
                    raise
                reason = f"server unreachable ({type(exc).__name__}: {exc})"
            else:
                if response.status_code in ok:
                    if attempt:
                        self.on_recovered()
                    return response
                problem = _problem(response)
                if response.status_code < 500 and problem["type"] not in _RETRIED_PROBLEMS:
                    raise ServerRefused(f"{method} {path}: {response.status_code} {problem['detail']}",
                                        problem_type=problem["type"], status=response.status_code,
                                        problem=problem)
                if not retry:
                    raise ServerRefused(f"{method} {path}: {response.status_code} {problem['detail']}",
                                        problem_type=problem["type"], status=response.status_code,
                                        problem=problem)
                reason = f"server answered {response.status_code} {problem['type']}"
            attempt += 1
            delay = min(self.settings.retry_max_s, self.settings.retry_initial_s * 2 ** (attempt - 1))
            self.on_wait(attempt, delay, reason)
            if self.stop.wait(delay):
                raise Stopped(f"stopped while waiting for the server ({reason})")

    # --- the agent ----------------------------------------------------------------------------------------

    def register(self, state: dict[str, Any]) -> dict[str, Any]:
        """Register (or update) the agent of the rig; another lab's rig is refused as ``rig-not-found``."""
        body = {"rig_id": self.settings.rig_id, "name": self.settings.name, "version": __version__,
                "heartbeat_s": self.settings.heartbeat_s, "state": state}
        try:
            return self.request("POST", "/agents", ok=(200, 201), json=body).json()
        except ServerRefused as exc:
            if exc.fields.get("status") == 404 and exc.fields["problem"].get("resource") == "rig":
                raise ServerRefused(f"rig {self.settings.rig_id} is not a rig of the lab of the API token's user "
                                    "(the server does not find it)", problem_type="rig-not-found",
                                    status=404, rig_id=self.settings.rig_id) from None
            if exc.fields.get("status") == 401:
                raise ServerRefused(f"the server refused the agent's API token: {exc.fields['problem']['detail']}",
                                    problem_type=exc.type, status=401) from None
            raise

    def send_state(self, agent_id: int, state: dict[str, Any]) -> None:
        """One heartbeat, not retried (the next one will be sent anyway)."""
        self.request("PUT", f"/agents/{agent_id}/state", json=state, retry=False, timeout_s=10.0)

    def next_command(self, agent_id: int) -> dict[str, Any] | None:
        wait_s = self.settings.poll_wait_s
        response = self.request("GET", f"/agents/{agent_id}/commands/next", ok=(200, 204),
                                params={"wait_s": wait_s}, timeout_s=wait_s + 30.0)
        return response.json() if response.status_code == 200 else None

    def finish_command(self, agent_id: int, command_id: int, status: str, detail: str,
                       problem: dict[str, Any] | None = None) -> None:
        self.request("POST", f"/agents/{agent_id}/commands/{command_id}/result",
                     json={"status": status, "detail": detail[:4000], "problem": problem})

    # --- trials -------------------------------------------------------------------------------------------

    def create_trial(self, session_id: int, name: str, kind: str) -> dict[str, Any]:
        return self.request("POST", "/trials", ok=(201,), json={"session_id": session_id,
                                                               "rig_id": self.settings.rig_id,
                                                               "kind": kind, "name": name}).json()

    def put_capture(self, trial_id: int, agent_id: int, report: dict[str, Any]) -> None:
        self.request("PUT", f"/trials/{trial_id}/capture", json={"agent_id": agent_id, "report": report})

    def request_processing(self, trial_id: int, agent_id: int) -> dict[str, Any]:
        """``POST /trials/{id}/process`` with an idempotency key, so that a repeated request is one job."""
        return self.request("POST", f"/trials/{trial_id}/process", ok=(200, 201, 202), json={},
                            headers={"Idempotency-Key": f"agent-{agent_id}-trial-{trial_id}"}).json()

    # --- resumable uploads --------------------------------------------------------------------------------

    def _upload_path(self, trial_id: int, camera: str, upload_id: str | None = None) -> str:
        path = f"/trials/{trial_id}/videos/{camera}/uploads"
        return f"{path}/{upload_id}" if upload_id else path

    def open_upload(self, trial_id: int, camera: str, size_bytes: int, sha256: str, content_type: str) -> str:
        body = {"size_bytes": size_bytes, "sha256": sha256, "content_type": content_type}
        return self.request("POST", self._upload_path(trial_id, camera), ok=(201,), json=body).json()["id"]

    def upload_offset(self, trial_id: int, camera: str, upload_id: str) -> int | None:
        """The committed offset of an open upload; ``None`` if it is gone, complete, aborted or expired."""
        try:
            upload = self.request("GET", self._upload_path(trial_id, camera, upload_id)).json()
        except ServerRefused as exc:
            if exc.fields.get("status") == 404:
                return None
            raise
        return upload["offset"] if upload["status"] == "open" else None

    def put_chunk(self, trial_id: int, camera: str, upload_id: str, offset: int, chunk: bytes,
                  size_bytes: int) -> int:
        """Send one chunk from ``offset`` (one try); the new committed offset. ``ServerRefused``
        ``offset-mismatch`` carries the server's offset in ``problem``."""
        headers = {"Content-Type": "application/octet-stream",
                   "Content-Range": f"bytes {offset}-{offset + len(chunk) - 1}/{size_bytes}"}
        response = self.request("PATCH", self._upload_path(trial_id, camera, upload_id), content=chunk,
                                headers=headers, retry=False)
        return response.json()["offset"]

    def complete_upload(self, trial_id: int, camera: str, upload_id: str, sha256: str) -> dict[str, Any]:
        return self.request("POST", f"{self._upload_path(trial_id, camera, upload_id)}/complete",
                            json={"sha256": sha256}).json()

    def stored_video_checksum(self, trial_id: int, camera: str) -> str | None:
        """The SHA-256 of the camera's video the server holds for the trial, if any."""
        inputs = self.request("GET", f"/trials/{trial_id}/inputs").json()
        return next((v["checksum"] for v in inputs["videos"] if v["camera"] == camera), None)
