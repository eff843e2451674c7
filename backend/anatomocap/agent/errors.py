"""The agent's expected failures: each has a stable ``type`` slug and a detail naming the problem; the
command line prints ``error [type]: detail`` and exits with status 2."""

from __future__ import annotations

from typing import Any


class AgentError(Exception):
    """An expected failure of the agent. ``fields`` hold structured details (camera, frames, status)."""

    type = "agent-error"

    def __init__(self, detail: str, *, problem_type: str | None = None, **fields: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        self.fields = fields
        if problem_type is not None:
            self.type = problem_type

    def as_problem(self) -> dict[str, Any]:
        return {"type": self.type, "detail": self.detail, **self.fields}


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
