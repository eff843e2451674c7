"""The route class of every API route: media type and size checks on request bodies.

- A body whose media type is not the route's (JSON for models; form or multipart for forms; multipart for
  file uploads) is refused with 415 before anything runs, naming what was sent and what is accepted.
  (FastAPI alone reads a JSON body sent as ``text/plain`` as raw bytes and answers an obscure 422.)
  Requiring ``application/json`` also keeps cross-site HTML forms, which cannot send it, away from the
  cookie-authenticated JSON routes.
- A JSON body that is not UTF-8 text (RFC 8259 §8.1), has NaN or Infinity (not JSON: RFC 8259 §6), or
  is nested too deeply to parse, is refused with 400 ``invalid-json`` before validation, so no non-finite
  number reaches a use-case or a stored record.
- Such bodies are limited to the settings' ``max_request_bytes`` (413): a too large ``Content-Length`` is
  refused at once, a chunked body as soon as it passes the limit, so nothing large is read or spooled.

Routes that stream a raw body themselves (uploads of videos and detections) declare no body parameters and
are left alone: they apply their own limits.

Every route with a request body documents these problems in the OpenAPI document: 400 (a body that cannot
be parsed, e.g. malformed JSON, or a client gone mid-body), 413 and 415.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Coroutine
from typing import Any

from fastapi import Request, Response, params
from fastapi.routing import APIRoute
from starlette.types import Message, Receive

from anatomocap.api.problems import PROBLEM_JSON, ApiProblem

#: Problems of any route with a request body, for the OpenAPI document.
BODY_PROBLEMS: dict[int, str] = {400: "The body cannot be parsed (malformed JSON or form, a client gone "
                                      "mid-body)", 413: "The body is too large", 415: "Unsupported media type"}
_PROBLEM_CONTENT = {PROBLEM_JSON: {"schema": {"$ref": "#/components/schemas/Problem"}}}

_FORM = ("application/x-www-form-urlencoded", "multipart/form-data")


def _accepted_media_types(route: APIRoute) -> tuple[str, ...]:
    # FastAPI combines the body parameters into ``body_field``: File if any is a file, else Form if any is a
    # form field, else a JSON body.
    if route.body_field is None:
        return ()
    if isinstance(route.body_field.field_info, params.File):
        return ("multipart/form-data",)
    if isinstance(route.body_field.field_info, params.Form):
        return _FORM
    return ("application/json",)


def _media_type_accepted(media_type: str, accepted: tuple[str, ...]) -> bool:
    if media_type in accepted:
        return True
    return "application/json" in accepted and media_type.startswith("application/") and media_type.endswith(
        "+json")


def _too_large(limit: int) -> ApiProblem:
    return ApiProblem(413, "content-too-large", f"the request body exceeds the limit of {limit} bytes",
                      limit_bytes=limit)


def _not_json(constant: str) -> None:
    raise ValueError(f"{constant} is not a JSON number")


def _check_json(body: bytes) -> None:
    """400 ``invalid-json`` for a body that is not UTF-8 text (RFC 8259 §8.1; Python's parser would also take
    UTF-16 and UTF-32), NaN/Infinity or too deep nesting; malformed JSON is left to FastAPI (422)."""
    try:
        json.loads(body.decode("utf-8"), parse_constant=_not_json)
    except UnicodeDecodeError as exc:
        raise ApiProblem(400, "invalid-json", "the request body is not acceptable JSON: it is not UTF-8 text "
                         f"(byte {exc.start})") from None
    except json.JSONDecodeError:
        return
    except (ValueError, RecursionError) as exc:
        detail = str(exc) if isinstance(exc, ValueError) else "the JSON body is nested too deeply"
        raise ApiProblem(400, "invalid-json", f"the request body is not acceptable JSON: {detail}") from None


def _replay(body: bytes) -> Receive:
    sent = False

    async def receive() -> Message:
        nonlocal sent
        if sent:
            return {"type": "http.disconnect"}
        sent = True
        return {"type": "http.request", "body": body, "more_body": False}

    return receive


def _limited(receive: Receive, limit: int) -> Receive:
    received = 0

    async def limited_receive() -> Message:
        nonlocal received
        message = await receive()
        if message["type"] == "http.request":
            received += len(message.get("body", b""))
            if received > limit:
                raise _too_large(limit)
        return message

    return limited_receive


class ApiRoute(APIRoute):
    """``APIRoute`` that checks the media type (415) and size (413) of request bodies."""

    def __init__(self, path: str, endpoint: Callable[..., Any], **kwargs: Any) -> None:
        super().__init__(path, endpoint, **kwargs)
        if self.body_field is not None or "requestBody" in (self.openapi_extra or {}):
            for status, description in BODY_PROBLEMS.items():
                self.responses.setdefault(status, {"description": description, "content": _PROBLEM_CONTENT})

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()
        accepted = _accepted_media_types(self)
        if not accepted:
            return handler

        async def checked(request: Request) -> Response:
            length = request.headers.get("content-length")
            if length is None and "transfer-encoding" not in request.headers or length == "0":
                return await handler(request)
            media_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
            if not _media_type_accepted(media_type, accepted):
                raise ApiProblem(415, "unsupported-media-type",
                                 f"a body of type {media_type or '(none)'} is not accepted here; "
                                 f"send {' or '.join(accepted)}",
                                 content_type=media_type or None, accepted=list(accepted))
            limit = request.app.state.settings.max_request_bytes
            if length is not None and length.isdigit() and int(length) > limit:
                raise _too_large(limit)
            limited = Request(request.scope, _limited(request.receive, limit))
            if accepted == ("application/json",):
                body = await limited.body()
                _check_json(body)
                limited = Request(request.scope, _replay(body))
            return await handler(limited)

        return checked
