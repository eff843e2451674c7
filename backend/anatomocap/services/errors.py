"""Expected failures of the use-cases: typed errors of the one hierarchy (``anatomocap.core.errors``), each
with the HTTP status the API answers it with (``api/problems.py``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from anatomocap.core.errors import AnatomocapError


class ServiceError(AnatomocapError, type="service-error", title="Request failed"):
    """Base of the use-case failures: what the stored state, the actor's role or a rule of the use-case
    refuses. ``detail`` names the record or value at fault, ``fields`` the ids and names."""


class NotFound(ServiceError, type="not-found", title="Not found", status=404):
    """No such record, or one the actor may not see (another lab's ids are not found, never forbidden)."""

    def __init__(self, resource: str, resource_id: int | str) -> None:
        super().__init__(f"{resource} {resource_id} not found", resource=resource, id=resource_id)


class Conflict(ServiceError, type="conflict", title="Conflict", status=409):
    """The request contradicts the stored state (duplicate code, record still in use, wrong status)."""


class InUse(Conflict, type="in-use"):
    """A record that other records still refer to cannot be deleted (``resource`` and ``id`` name it)."""

    def __init__(self, resource: str, resource_id: int, detail: str, **fields: Any) -> None:
        super().__init__(detail, resource=resource, id=resource_id, **fields)


class PermissionDenied(ServiceError, type="forbidden", title="Forbidden", status=403):
    """The actor's role does not allow the action."""


class AuthenticationFailed(ServiceError, type="unauthorized", title="Authentication required", status=401):
    """Missing, wrong, expired or revoked credentials."""


class TooManyRequests(ServiceError, type="too-many-requests", title="Too many requests", status=429):
    """Too many attempts in a short time (login throttling); ``retry_after_s`` says when to try again."""


class InvalidInput(ServiceError, type="invalid-input", title="Invalid input", status=422):
    """A value that passed the schema but breaks a rule of the use-case (e.g. a too short password)."""


def renamed_error(exc: AnatomocapError, names: Mapping[Path, str]) -> AnatomocapError:
    """The error with each file's path (and bare file name) replaced by its display name: the upload's
    name, or the camera a stored video belongs to, never a temporary or storage file name. Strings nested
    in the error's fields (lists, dicts: a failure per camera) are renamed too."""

    def clean(value: Any) -> Any:
        if isinstance(value, str):
            for path, display in names.items():
                value = value.replace(str(path), display).replace(path.name, display)
            return value
        if isinstance(value, dict):
            return {clean(key): clean(item) for key, item in value.items()}
        if isinstance(value, list | tuple):
            return [clean(item) for item in value]
        return value

    return type(exc)(clean(exc.detail), problem_type=exc.type,
                     **{key: clean(value) for key, value in exc.fields.items()})
