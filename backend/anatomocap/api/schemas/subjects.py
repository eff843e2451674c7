"""Subjects and capture sessions."""

from __future__ import annotations

import datetime as dt
from typing import Annotated

from pydantic import AliasPath, Field, StringConstraints, field_validator

from anatomocap.api.schemas.common import DbInt, In, Label, Notes, Out, Patch
from anatomocap.db.enums import Sex

Code = Annotated[str, StringConstraints(strip_whitespace=True, min_length=1, max_length=64,
                                        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")]
HeightM = Annotated[float, Field(gt=0.3, lt=3.0, description="Standing height, metres.")]
MassKg = Annotated[float, Field(gt=1.0, lt=500.0, description="Body mass, kilograms.")]
BirthYear = Annotated[int, Field(ge=1900, le=2200)]


def _not_future(year: int | None) -> int | None:
    if year is not None and year > dt.date.today().year:
        raise ValueError(f"birth year {year} is in the future")
    return year


class SubjectFields(In):
    sex: Sex | None = None
    height_m: HeightM | None = None
    mass_kg: MassKg | None = None
    birth_year: BirthYear | None = None
    notes: Notes = ""

    _birth_year = field_validator("birth_year")(_not_future)


class SubjectCreate(SubjectFields):
    code: Code = Field(description="Pseudonymous code, unique within the lab (no names).")
    lab_id: DbInt | None = Field(None, description="Admins only: the lab; others create in their own.")


class SubjectUpdate(Patch):
    required = frozenset({"code", "notes"})

    code: Code | None = None
    sex: Sex | None = None
    height_m: HeightM | None = None
    mass_kg: MassKg | None = None
    birth_year: BirthYear | None = None
    notes: Notes | None = None

    _birth_year = field_validator("birth_year")(_not_future)


class SubjectOut(Out):
    id: DbInt
    lab_id: DbInt
    code: str
    sex: Sex | None
    height_m: float | None
    mass_kg: float | None
    birth_year: int | None
    notes: str
    created_at: dt.datetime


class SessionCreate(In):
    subject_id: DbInt
    date: dt.date
    condition: Label = ""
    assistive_device: Label = ""
    notes: Notes = ""


class SessionUpdate(Patch):
    required = frozenset({"date", "condition", "assistive_device", "notes"})

    date: dt.date | None = None
    condition: Label | None = None
    assistive_device: Label | None = None
    notes: Notes | None = None


class SessionOut(Out):
    id: DbInt
    subject_id: DbInt
    subject_code: str = Field(validation_alias=AliasPath("subject", "code"),
                              description="The pseudonymous code of the session's subject.")
    date: dt.date
    condition: str
    assistive_device: str
    notes: str
    in_reference_group: bool = Field(description="One of the lab's reference group (the report's band).")
    created_at: dt.datetime
