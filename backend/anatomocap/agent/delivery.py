"""Delivery of a stopped recording from the spool: the capture report, then each camera's video through the
service's resumable upload, then (when asked) the processing request; the trial's folder is removed last.

Each camera's video is one upload of ``head ‖ segments ‖ index`` (see ``anatomocap.agent.spool``), opened
with its size and SHA-256 and sent in chunks of ``upload_chunk_bytes``. The upload id is kept in the
manifest, so an agent restarted mid-upload asks the server for the committed offset and goes on from there;
a chunk cut mid-way is lost only on the server side (it keeps whole chunks), and the agent resends it.
The server checks the SHA-256 of the whole video when the upload completes; only then are the camera's
segments deleted. A checksum mismatch (the server discards the upload) is sent again from the start.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx

from anatomocap.agent.client import ServiceClient
from anatomocap.agent.errors import AgentError, ServerRefused, Stopped
from anatomocap.agent.spool import CONTENT_TYPE, MANIFEST, Spool, read_json, read_parts, video_parts, write_json

#: Whole-video resends after a checksum mismatch before giving up.
MAX_RESENDS = 3


def _retried(exc: Exception) -> bool:
    """A chunk failure worth retrying after a wait (rather than a refusal)."""
    if isinstance(exc, httpx.TransportError):
        return True
    return isinstance(exc, ServerRefused) and (exc.fields.get("status", 0) >= 500 or exc.type == "upload-busy")


def upload_video(client: ServiceClient, folder: Path, manifest: dict[str, Any], camera: str,
                 progress: Callable[[str, int, int], None]) -> None:
    """Send the camera's video until the server holds it with the manifest's SHA-256."""
    trial_id, video = manifest["trial_id"], manifest["videos"][camera]
    parts = video_parts(folder, camera, video["segments"])
    size, sha256 = video["size_bytes"], video["sha256"]
    chunk_bytes = client.settings.upload_chunk_bytes
    resends, attempt = 0, 0
    while True:
        offset = client.upload_offset(trial_id, camera, video["upload_id"]) if video["upload_id"] else None
        if offset is None:
            video["upload_id"] = client.open_upload(trial_id, camera, size, sha256, CONTENT_TYPE)
            write_json(folder / MANIFEST, manifest)
            offset = 0
        while offset < size:
            chunk = b"".join(read_parts(parts, offset, min(chunk_bytes, size - offset)))
            try:
                offset = client.put_chunk(trial_id, camera, video["upload_id"], offset, chunk, size)
                attempt = 0
            except (httpx.TransportError, ServerRefused) as exc:
                if isinstance(exc, ServerRefused) and exc.type == "offset-mismatch":
                    offset = exc.fields["problem"]["offset"]
                    continue
                if isinstance(exc, ServerRefused) and exc.type == "upload-closed":
                    break
                if not _retried(exc):
                    raise
                attempt += 1
                delay = min(client.settings.retry_max_s, client.settings.retry_initial_s * 2 ** (attempt - 1))
                client.on_wait(attempt, delay, f"chunk at byte {offset} of {camera} failed ({exc})")
                if client.stop.wait(delay):
                    raise Stopped(f"stopped during the upload of trial {trial_id} {camera}") from None
                offset = client.upload_offset(trial_id, camera, video["upload_id"])
                if offset is None:
                    break
                client.on_recovered()
            progress(camera, offset, size)
        else:
            try:
                client.complete_upload(trial_id, camera, video["upload_id"], sha256)
                return
            except ServerRefused as exc:
                if exc.type == "upload-closed" and client.stored_video_checksum(trial_id, camera) == sha256:
                    return  # completed before, the answer was lost
                if exc.type != "checksum-mismatch":
                    raise
                resends += 1
                if resends > MAX_RESENDS:
                    raise AgentError(f"trial {trial_id} {camera}: the server received other bytes than the spool "
                                     f"holds {resends} times (SHA-256 mismatch)", problem_type="checksum-mismatch",
                                     camera=camera) from None
        video["upload_id"] = None
        write_json(folder / MANIFEST, manifest)


def deliver(client: ServiceClient, spool: Spool, folder: Path, agent_id: int,
            progress: Callable[[str, int, int], None]) -> dict[str, Any]:
    """Deliver one stopped recording and remove it from the spool; returns its final manifest."""
    manifest = read_json(folder / MANIFEST)
    trial_id = manifest["trial_id"]
    if not manifest["capture_reported"]:
        client.put_capture(trial_id, agent_id, manifest["sync"])
        manifest["capture_reported"] = True
        write_json(folder / MANIFEST, manifest)
    for camera in manifest["cameras"]:
        video = manifest["videos"][camera]
        if video["done"]:
            continue
        upload_video(client, folder, manifest, camera, progress)
        video["done"] = True
        write_json(folder / MANIFEST, manifest)
        shutil.rmtree(folder / camera)  # the server confirmed the SHA-256 of these bytes
        spool.rescan()
    if manifest["process"] and manifest["job_id"] is None:
        manifest["job_id"] = client.request_processing(trial_id, agent_id)["id"]
        write_json(folder / MANIFEST, manifest)
    shutil.rmtree(folder)
    spool.rescan()
    return manifest
