"""RFC 9457 problem details (``application/problem+json``) for every error the API answers.

A document has ``type`` (a stable slug, the same as the error class's ``type``), ``title``, ``status``,
``detail``, ``instance`` (the request path) and the error's structured fields. Sources:

- ``anatomocap.core.errors.AnatomocapError``, the typed errors, with their class's status, type and fields:
  the use-cases' (``anatomocap.services.errors``) not found 404, conflict 409, forbidden 403,
  unauthenticated 401 (with ``WWW-Authenticate``), invalid input 422, too many requests 429 (with
  ``Retry-After``), and content the pipeline cannot use (corrupt calibration, detections, trajectories) 422;
- ``ApiProblem`` (HTTP-level: unsupported media type 415, too large 413, CSRF 403);
- request validation: 422 ``validation-error`` with ``errors`` [{loc, field, msg, type, ctx?}] (input values are
  not echoed: they may be passwords);
- Starlette's HTTP errors (unknown route 404, method 405, ...), the database being unreachable (503), and
  anything unexpected (500, no internals).
"""

from __future__ import annotations

import logging
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict
from sqlalchemy.exc import OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from anatomocap.core.errors import AnatomocapError

PROBLEM_JSON = "application/problem+json"
logger = logging.getLogger(__name__)

_HTTP_TYPES = {
    400: "bad-request", 401: "unauthorized", 403: "forbidden", 404: "not-found", 405: "method-not-allowed",
    406: "not-acceptable", 409: "conflict", 411: "length-required", 413: "content-too-large",
    415: "unsupported-media-type", 422: "unprocessable-content", 429: "too-many-requests",
}


class Problem(BaseModel):
    """The problem document, for the OpenAPI description (extension members are allowed)."""

    model_config = ConfigDict(extra="allow")

    type: str
    title: str
    status: int
    detail: str
    instance: str


#: ``responses=`` for routers: the problems every authenticated route may answer.
PROBLEM_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {"model": Problem, "content": {PROBLEM_JSON: {}}, "description": HTTPStatus(status).phrase}
    for status in (401, 403, 404, 409, 422)
}

#: ``responses=`` of a route whose feature needs an optional part of the install (``core.extras``): 501
#: ``extra-not-installed`` where it is missing.
NEEDS_EXTRA_RESPONSES: dict[int | str, dict[str, Any]] = {
    501: {"model": Problem, "content": {PROBLEM_JSON: {}},
          "description": "Not implemented by this installation: it lacks the optional part the feature needs"},
}


class ApiProblem(StarletteHTTPException):
    """An HTTP-level problem raised by the API layer itself.

    An ``HTTPException`` so that it passes through FastAPI's body reading (which turns other exceptions
    raised while receiving into a bare 400).
    """

    def __init__(self, status: int, problem_type: str, detail: str, *, headers: dict[str, str] | None = None,
                 **fields: Any) -> None:
        super().__init__(status, detail, headers)
        self.type = problem_type
        self.fields = fields


def problem_response(request: Request, status: int, problem_type: str, detail: str, *,
                     title: str | None = None, headers: dict[str, str] | None = None,
                     **fields: Any) -> JSONResponse:
    """The problem document; the standard members win over fields of the same name."""
    body: dict[str, Any] = {
        "type": problem_type,
        "title": title or HTTPStatus(status).phrase,
        "status": status,
        "detail": detail,
        "instance": request.url.path,
    }
    body.update((key, value) for key, value in fields.items() if key not in body)
    return JSONResponse(jsonable_encoder(body), status_code=status, media_type=PROBLEM_JSON, headers=headers)


def _typed_error(request: Request, exc: AnatomocapError) -> JSONResponse:
    headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
    if exc.status == 429:
        headers = {"Retry-After": str(exc.fields["retry_after_s"])}
    return problem_response(request, exc.status, exc.type, exc.detail, title=exc.title, headers=headers,
                            **exc.fields)


def _api_problem(request: Request, exc: ApiProblem) -> JSONResponse:
    return problem_response(request, exc.status_code, exc.type, exc.detail, headers=exc.headers, **exc.fields)


def _context(error: dict) -> dict:
    """The error's constraint (``{"ctx": {"lt": 3.0}}``, ``{"ctx": {"min_length": 1}}``) so that the page can
    say the range in words; numbers and text only (a validator's exception becomes its message)."""
    ctx = error.get("ctx")
    if not ctx:
        return {}
    return {"ctx": {key: value if isinstance(value, (int, float, str, bool)) else str(value)
                    for key, value in ctx.items()}}


def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = [
        {"loc": list(e["loc"]), "field": ".".join(str(p) for p in e["loc"][1:]) or str(e["loc"][0]),
         "msg": e["msg"], "type": e["type"], **_context(e)}
        for e in exc.errors()
    ]
    fields = ", ".join(sorted({e["field"] for e in errors}))
    return problem_response(request, 422, "validation-error", f"the request is not valid: {fields}",
                            title="Invalid request", errors=errors)


def _http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    status = exc.status_code
    detail = exc.detail if isinstance(exc.detail, str) else HTTPStatus(status).phrase
    if status == 404 and detail == HTTPStatus(404).phrase:
        detail = f"no such resource: {request.method} {request.url.path}"
    return problem_response(request, status, _HTTP_TYPES.get(status, f"http-{status}"), detail,
                            headers=dict(exc.headers) if exc.headers else None)


def _database_unavailable(request: Request, exc: OperationalError) -> JSONResponse:
    logger.warning("database unavailable during %s %s: %s", request.method, request.url.path, exc.orig)
    return problem_response(request, 503, "database-unavailable",
                            "the database cannot be reached just now; retry shortly",
                            headers={"Retry-After": "5"})


def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    logger.exception("unexpected error during %s %s", request.method, request.url.path, exc_info=exc)
    return problem_response(request, 500, "internal-error",
                            "an unexpected error occurred; it has been logged")


def install_problem_handlers(app: FastAPI) -> None:
    """Answer every error of ``app`` with a problem document."""
    app.add_exception_handler(AnatomocapError, _typed_error)
    app.add_exception_handler(ApiProblem, _api_problem)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(OperationalError, _database_unavailable)
    app.add_exception_handler(Exception, _unexpected)
