"""Dependencies of the routes: settings, the database session, the authenticated principal, roles,
pagination, the ``Location`` of what a request created.

Authentication: a bearer API token (``Authorization: Bearer amc_…``) or the browser session cookie. With
the cookie, every unsafe method (POST, PUT, PATCH, DELETE) must also carry the session's CSRF token in the
``X-CSRF-Token`` header (double submit, compared in constant time); a bearer token needs none, since
browsers never attach it by themselves.

The dependencies that only read the request or their inputs are ``async def``: FastAPI runs every plain
``def`` dependency in a worker thread of its own, a hop to the thread pool and back per request each (issue #34);
those that query the database (``get_principal``) stay plain functions, off the event loop.
"""

from __future__ import annotations

import hmac
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, Query, Request, Response
from fastapi.security import OAuth2PasswordBearer
from sqlalchemy.orm import Session

from anatomocap.api.problems import ApiProblem
from anatomocap.db.base import utcnow
from anatomocap.db.enums import Role
from anatomocap.db.models import ApiToken, BrowserSession, User
from anatomocap.services import auth
from anatomocap.services.common import Actor
from anatomocap.services.errors import AuthenticationFailed
from anatomocap.settings import Settings

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
TOKEN_URL = "/api/v1/auth/token"

_bearer = OAuth2PasswordBearer(tokenUrl=TOKEN_URL, auto_error=False,
                               description="A token from POST /auth/token or a personal token.")


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_db(request: Request) -> AsyncIterator[Session]:
    """A session per request (``api/request_sessions.py``: waited for without taking a worker thread); what a
    use-case did not commit is rolled back at the end."""
    db = await request.app.state.request_sessions.open()
    try:
        yield db
    finally:
        db.close()


async def get_passwords(request: Request) -> auth.Passwords:
    return request.app.state.passwords


CurrentSettings = Annotated[Settings, Depends(get_settings)]
Db = Annotated[Session, Depends(get_db)]
PasswordsDep = Annotated[auth.Passwords, Depends(get_passwords)]


@dataclass(frozen=True)
class Principal:
    """The authenticated user and the credential used (exactly one of ``token`` and ``browser_session``)."""

    user: User
    token: ApiToken | None = None
    browser_session: BrowserSession | None = None

    @property
    def actor(self) -> Actor:
        return Actor(user_id=self.user.id, role=self.user.role, lab_id=self.user.lab_id)


def get_principal(request: Request, db: Db, settings: CurrentSettings,
                  bearer: Annotated[str | None, Depends(_bearer)]) -> Principal:
    """The caller, from a bearer token or the session cookie (+ CSRF header on unsafe methods).

    Raises:
        AuthenticationFailed: no credential (``not-authenticated``), or an invalid or expired one.
        ApiProblem: 403 ``csrf-failed``: cookie authentication of an unsafe method without the right header.
    """
    now = utcnow()
    if bearer:
        token = auth.resolve_token(db, bearer, now)
        return Principal(user=token.user, token=token)
    cookie = request.cookies.get(settings.cookie_name)
    if not cookie:
        raise AuthenticationFailed("log in, or send an API token as 'Authorization: Bearer <token>'",
                                   problem_type="not-authenticated")
    session = auth.resolve_browser_session(db, cookie, request.app.state.secret_key, now)
    if request.method not in SAFE_METHODS:
        sent = request.headers.get(settings.csrf_header, "")
        if not hmac.compare_digest(sent.encode(), session.csrf_token.encode()):
            raise ApiProblem(403, "csrf-failed",
                             f"{request.method} with the session cookie needs the {settings.csrf_header} "
                             "header with the CSRF token returned at login", header=settings.csrf_header)
    return Principal(user=session.user, browser_session=session)


CurrentPrincipal = Annotated[Principal, Depends(get_principal)]


async def current_actor(principal: CurrentPrincipal) -> Actor:
    return principal.actor


CurrentActor = Annotated[Actor, Depends(current_actor)]


def require_roles(*roles: Role):
    """A dependency giving the actor if it has one of ``roles`` (else a 403 problem)."""

    async def dependency(actor: CurrentActor) -> Actor:
        actor.require(*roles)
        return actor

    return dependency


ManagerActor = Annotated[Actor, Depends(require_roles(Role.admin, Role.lab_manager))]
AdminActor = Annotated[Actor, Depends(require_roles(Role.admin))]


@dataclass(frozen=True)
class Window:
    limit: int
    offset: int


async def page_window(limit: Annotated[int, Query(ge=1, le=500, description="Items per page.")] = 50,
                      offset: Annotated[int, Query(ge=0, le=2**63 - 1, description="Items skipped.")] = 0) -> Window:
    return Window(limit=limit, offset=offset)


PageWindow = Annotated[Window, Depends(page_window)]


@dataclass(frozen=True)
class Location:
    """The ``Location`` header of a response that created something (a record, a job)."""

    request: Request
    response: Response

    def set(self, route: str, **path_params: Any) -> None:
        """Point it at the route (by name) that reads what was created."""
        self.response.headers["Location"] = str(self.request.url_for(route, **path_params))


async def location(request: Request, response: Response) -> Location:
    return Location(request, response)


NewLocation = Annotated[Location, Depends(location)]
