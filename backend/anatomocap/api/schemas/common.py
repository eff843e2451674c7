"""Shared pieces of the schemas: ORM-readable models, pages, partial updates, constrained strings."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Generic, TypeVar

import annotated_types
from pydantic import BaseModel, ConfigDict, StringConstraints, model_validator

T = TypeVar("T")

#: A short human label (names, conditions): trimmed, no control characters.
Label = Annotated[str, StringConstraints(strip_whitespace=True, max_length=200,
                                         pattern=r"^[^\x00-\x1f\x7f]*$")]
#: Free text (newlines and tabs allowed, no NUL, which PostgreSQL cannot store and SQLite truncates at).
Notes = Annotated[str, StringConstraints(max_length=10_000, pattern=r"^[^\x00]*$")]
#: An integer the database's integer columns hold (ids: ``INTEGER``, signed 32 bits on PostgreSQL, 64 on SQLite);
#: a larger one is a 422, not a 500 from the database.
DbInt = Annotated[int, annotated_types.Interval(ge=-(2**31), le=2**31 - 1)]


class Out(BaseModel):
    """A response model read from ORM objects."""

    model_config = ConfigDict(from_attributes=True)


class In(BaseModel):
    """A request model: unknown fields are errors, not silently dropped."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Patch(In):
    """A partial update: only the fields sent change; ``required`` fields may be omitted but not null."""

    required: ClassVar[frozenset[str]] = frozenset()

    @model_validator(mode="before")
    @classmethod
    def _no_null_for_required(cls, data: Any) -> Any:
        if isinstance(data, dict):
            nulls = sorted(k for k in cls.required if k in data and data[k] is None)
            if nulls:
                raise ValueError(f"{', '.join(nulls)} cannot be null")
        return data

    def changes(self) -> dict[str, Any]:
        return self.model_dump(exclude_unset=True)


class Page(BaseModel, Generic[T]):
    """One page of a list: ``total`` items match, ``items`` are those from ``offset``, at most ``limit``."""

    items: list[T]
    total: int
    limit: int
    offset: int


def page_of(schema: type[Out], page: Any) -> Page[Any]:
    """A services ``Page`` of ORM objects as the response page of ``schema``."""
    return Page[schema](items=[schema.model_validate(item) for item in page.items], total=page.total,
                        limit=page.limit, offset=page.offset)
