"""Authentication: bearer tokens for tools, a cookie session for browsers, personal API tokens."""

from __future__ import annotations

from datetime import timedelta
from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response, status
from fastapi.security import OAuth2PasswordRequestForm

from anatomocap.api.deps import CurrentActor, CurrentPrincipal, CurrentSettings, Db, PageWindow, PasswordsDep
from anatomocap.api.problems import PROBLEM_JSON, PROBLEM_RESPONSES, Problem
from anatomocap.api.routing import ApiRoute
from anatomocap.api.schemas.auth import (
    ApiTokenCreate,
    ApiTokenCreated,
    ApiTokenOut,
    LoginIn,
    LoginOut,
    MeOut,
    TokenOut,
)
from anatomocap.api.schemas.common import DbInt, Page, page_of
from anatomocap.api.schemas.users import UserOut
from anatomocap.db.base import utcnow
from anatomocap.db.enums import TokenKind
from anatomocap.services import auth

router = APIRouter(prefix="/auth", tags=["auth"], route_class=ApiRoute, responses=PROBLEM_RESPONSES)
_NO_STORE = {"Cache-Control": "no-store"}
#: The login routes also answer 429 (throttled or busy, with ``Retry-After``).
_THROTTLED = {429: {"model": Problem, "content": {PROBLEM_JSON: {}}, "description": "Too Many Requests",
                    "headers": {"Retry-After": {"schema": {"type": "integer"},
                                                "description": "Seconds until a login may be tried again."}}}}


def _authenticate(request: Request, db, passwords, username: str, password: str, now):
    """:func:`auth.authenticate` under the app's login throttle (429 before any hashing when over a limit)."""
    address = request.client.host if request.client else None
    with request.app.state.login_throttle.attempt(username, address):
        return auth.authenticate(db, passwords, username, password, now)


@router.post("/token", responses=_THROTTLED)
def issue_token(form: Annotated[OAuth2PasswordRequestForm, Depends()], request: Request, response: Response,
                db: Db, passwords: PasswordsDep, settings: CurrentSettings) -> TokenOut:
    """Exchange a username and password (form fields) for a bearer token (OAuth2 password flow)."""
    now = utcnow()
    user = _authenticate(request, db, passwords, form.username, form.password, now)
    token, secret = auth.issue_token(db, user, TokenKind.login, "POST /auth/token",
                                     timedelta(seconds=settings.token_lifetime_s), now)
    db.commit()
    response.headers.update(_NO_STORE)
    return TokenOut(access_token=secret, expires_at=token.expires_at)


@router.post("/login", responses=_THROTTLED)
def login(body: LoginIn, request: Request, response: Response, db: Db, passwords: PasswordsDep,
          settings: CurrentSettings) -> LoginOut:
    """Browser login: sets the httpOnly session cookie and returns the CSRF token for unsafe methods."""
    now = utcnow()
    user = _authenticate(request, db, passwords, body.username, body.password, now)
    session, cookie = auth.start_browser_session(db, user, timedelta(seconds=settings.session_lifetime_s),
                                                 request.app.state.secret_key, now)
    db.commit()
    response.set_cookie(settings.cookie_name, cookie, max_age=settings.session_lifetime_s, path="/",
                        domain=settings.cookie_domain, secure=settings.cookie_secure, httponly=True,
                        samesite=settings.cookie_samesite)
    response.headers.update(_NO_STORE)
    return LoginOut(csrf_token=session.csrf_token, expires_at=session.expires_at,
                    user=UserOut.model_validate(user))


@router.post("/logout", status_code=status.HTTP_204_NO_CONTENT)
def logout(principal: CurrentPrincipal, response: Response, db: Db, settings: CurrentSettings) -> None:
    """End the credential used: the browser session (and its cookie) or the bearer token."""
    if principal.browser_session is not None:
        auth.end_browser_session(db, principal.browser_session)
        response.delete_cookie(settings.cookie_name, path="/", domain=settings.cookie_domain,
                               secure=settings.cookie_secure, httponly=True,
                               samesite=settings.cookie_samesite)
    elif principal.token is not None:
        auth.revoke_token(db, principal.token)


@router.get("/me")
def me(principal: CurrentPrincipal, response: Response) -> MeOut:
    """The authenticated user, their lab and how they authenticated; with the session cookie, also the
    session's CSRF token, so that a tab opened after the login can write too.

    Handing the token to a GET keeps the double submit sound: only a page of this origin can read the
    answer (no CORS headers are sent, and the cookie is SameSite), and it is never cached (``no-store``).
    """
    user = principal.user
    session = principal.browser_session
    response.headers.update(_NO_STORE)
    return MeOut(**UserOut.model_validate(user).model_dump(), lab_name=user.lab.name if user.lab else None,
                 auth="token" if principal.token is not None else "cookie",
                 csrf_token=session.csrf_token if session is not None else None)


@router.get("/tokens")
def list_tokens(actor: CurrentActor, db: Db, window: PageWindow) -> Page[ApiTokenOut]:
    """Your API tokens (the secrets are never shown again)."""
    return page_of(ApiTokenOut, auth.list_tokens(db, actor, limit=window.limit, offset=window.offset))


@router.post("/tokens", status_code=status.HTTP_201_CREATED)
def create_token(body: ApiTokenCreate, actor: CurrentActor, response: Response, db: Db,
                 settings: CurrentSettings) -> ApiTokenCreated:
    """A personal API token for a tool; the secret is in the answer, and only there."""
    token, secret = auth.create_personal_token(db, actor, body.name, days=body.expires_in_days,
                                               max_days=settings.personal_token_max_days, now=utcnow())
    response.headers.update(_NO_STORE)
    return ApiTokenCreated(**ApiTokenOut.model_validate(token).model_dump(), token=secret)


@router.get("/tokens/{token_id}")
def get_token(token_id: DbInt, actor: CurrentActor, db: Db) -> ApiTokenOut:
    return ApiTokenOut.model_validate(auth.get_token(db, actor, token_id))


@router.delete("/tokens/{token_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_token(token_id: DbInt, actor: CurrentActor, db: Db) -> None:
    """Revoke one of your tokens at once."""
    auth.delete_token(db, actor, token_id)
