"""The agent's expected failures: each has a stable ``type`` slug and a detail naming the problem; the
command line prints ``error [type]: detail`` and exits with status 2."""

from __future__ import annotations

from typing import Any

from anatomocap.core.errors import AnatomocapError


class AgentError(AnatomocapError):
    """An expected failure of the agent. ``fields`` hold structured details (camera, frames, status);
    ``problem_type`` gives a more specific ``type`` than the class's."""

    type = "agent-error"
    title = "Capture agent error"

    def __init__(self, detail: str, *, problem_type: str | None = None, **fields: Any) -> None:
        super().__init__(detail, **fields)
        if problem_type is not None:
            self.type = problem_type


class InvalidAgentSettings(AgentError):
    type = "invalid-agent-settings"


class CameraUnavailable(AgentError):
    """A camera (device or replayed file) cannot be opened or stops delivering frames."""

    type = "camera-unavailable"


class ServerRefused(AgentError):
    """The server answered with a problem that retrying will not fix (wrong token, another lab's rig, ...);
    ``type`` is the server's problem type, ``status`` its HTTP status."""

    type = "server-refused"


class Stopped(AgentError):
    """The agent was asked to stop while waiting for the server."""

    type = "stopped"
