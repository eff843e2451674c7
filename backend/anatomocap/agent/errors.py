"""The agent's expected failures: each has a stable ``type`` slug and a detail naming the problem; the
command line prints ``error [type]: detail`` and exits with status 2."""

from __future__ import annotations

from anatomocap.core.errors import AnatomocapError


class AgentError(AnatomocapError, type="agent-error", title="Capture agent error"):
    """An expected failure of the agent. ``fields`` hold structured details (camera, frames, status);
    ``problem_type`` gives a more specific ``type`` than the class's."""


class InvalidAgentSettings(AgentError, type="invalid-agent-settings"):
    """The agent's settings file is missing or unreadable, or a field is missing or wrong."""


class CameraUnavailable(AgentError, type="camera-unavailable"):
    """A camera (device or replayed file) cannot be opened or stops delivering frames."""


class ServerRefused(AgentError, type="server-refused"):
    """The server answered with a problem that retrying will not fix (wrong token, another lab's rig, ...);
    ``type`` is the server's problem type, ``status`` its HTTP status."""


class Stopped(AgentError, type="stopped"):
    """The agent was asked to stop while waiting for the server."""
