"""Users and labs."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import Field, StringConstraints

from anatomocap.api.schemas.common import DbInt, In, Out
from anatomocap.db.enums import Role
from anatomocap.services.auth import USERNAME_PATTERN

#: Checked and normalised (trimmed, lower case) by the service: a ``invalid-username`` problem otherwise.
Username = Annotated[str, Field(min_length=1, max_length=80,
                                description=f"Stored trimmed and in lower case, then {USERNAME_PATTERN}.")]


class UserOut(Out):
    id: DbInt
    username: str
    role: Role
    lab_id: DbInt | None
    is_active: bool
    created_at: datetime
    last_login_at: datetime | None


class UserCreate(In):
    username: Username
    password: str = Field(min_length=1, max_length=1024, repr=False,
                          description="At least 8 characters, and not a common or easily guessed password.")
    role: Role
    lab_id: DbInt | None = Field(None, description="Required for lab managers and clinicians "
                                                 "(lab managers: their own lab, the default).")


class LabOut(Out):
    id: DbInt
    name: str
    created_at: datetime


class LabCreate(In):
    name: Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=120,
                                           pattern=r"^[^\x00-\x1f\x7f]*$")]
