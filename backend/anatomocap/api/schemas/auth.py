"""Login, tokens and the current user."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import Field

from anatomocap.api.schemas.common import DbInt, In, Label, Out
from anatomocap.api.schemas.users import UserOut
from anatomocap.db.enums import TokenKind


class TokenOut(Out):
    """OAuth2-style answer of ``POST /auth/token``."""

    access_token: str
    token_type: Literal["bearer"] = "bearer"
    expires_at: datetime


class LoginIn(In):
    username: str = Field(min_length=1, max_length=64)
    password: str = Field(min_length=1, max_length=1024, repr=False)


class LoginOut(Out):
    """The session cookie is set httpOnly; send ``csrf_token`` in ``X-CSRF-Token`` on unsafe methods."""

    csrf_token: str
    expires_at: datetime
    user: UserOut


class MeOut(UserOut):
    lab_name: str | None
    auth: Literal["token", "cookie"]
    csrf_token: str | None = Field(
        description="With the session cookie: the session's CSRF token, to send in X-CSRF-Token on unsafe "
                    "methods (so that every tab of the session can write, not only the one that logged in); "
                    "null with a bearer token, which needs none.")


class ApiTokenOut(Out):
    id: DbInt
    name: str
    kind: TokenKind
    prefix: str = Field(description="The token's first characters, to recognise it.")
    created_at: datetime
    expires_at: datetime
    last_used_at: datetime | None


class ApiTokenCreate(In):
    name: Label = Field(min_length=1, max_length=120)
    expires_in_days: int = Field(90, ge=1, description="At most the deployment's personal_token_max_days.")


class ApiTokenCreated(ApiTokenOut):
    token: str = Field(description="The secret: shown only now, store it.")
