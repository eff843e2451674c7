"""Expected failures of the use-cases. The API maps each class to an HTTP status and a problem+json document
(``api/problems.py``); like ``anatomocap.core.errors`` they carry a stable ``type`` slug and structured
fields."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from anatomocap.core.errors import AnatomocapError


class ServiceError(Exception):
    """Base of the use-case failures.

    Args:
        detail: human-readable explanation naming the record or value at fault.
        problem_type: a more specific ``type`` slug than the class default.
        **fields: structured facts (ids, names), JSON-serialisable.
    """

    type: str = "service-error"
    title: str = "Request failed"

    def __init__(self, detail: str, *, problem_type: str | None = None, **fields: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        self.fields = fields
        if problem_type is not None:
            self.type = problem_type


class NotFound(ServiceError):
    """No such record, or one the actor may not see (another lab's ids are not found, never forbidden)."""

    type = "not-found"
    title = "Not found"

    def __init__(self, resource: str, resource_id: int | str) -> None:
        super().__init__(f"{resource} {resource_id} not found", resource=resource, id=resource_id)


class Conflict(ServiceError):
    """The request contradicts the stored state (duplicate code, record still in use, wrong status)."""

    type = "conflict"
    title = "Conflict"


class PermissionDenied(ServiceError):
    """The actor's role does not allow the action."""

    type = "forbidden"
    title = "Forbidden"


class AuthenticationFailed(ServiceError):
    """Missing, wrong, expired or revoked credentials."""

    type = "unauthorized"
    title = "Authentication required"


class TooManyRequests(ServiceError):
    """Too many attempts in a short time (login throttling); ``retry_after_s`` says when to try again."""

    type = "too-many-requests"
    title = "Too many requests"


class InvalidInput(ServiceError):
    """A value that passed the schema but breaks a rule of the use-case (e.g. a too short password)."""

    type = "invalid-input"
    title = "Invalid input"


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

    return type(exc)(clean(exc.detail), **{key: clean(value) for key, value in exc.fields.items()})
