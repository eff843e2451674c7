"""Subjects (pseudonymous) and their capture sessions."""

from __future__ import annotations

import datetime as dt

from sqlalchemy import CheckConstraint, Date, ForeignKey, String, Text, UniqueConstraint, text
from sqlalchemy.orm import Mapped, mapped_column, relationship

from anatomocap.db.base import Base, CreatedAt, str_enum
from anatomocap.db.enums import Sex


class Subject(CreatedAt, Base):
    """A person recorded, known only by a code unique within the lab (no names are kept)."""

    __tablename__ = "subjects"
    __table_args__ = (
        UniqueConstraint("lab_id", "code"),
        CheckConstraint("height_m IS NULL OR height_m > 0", name="height_positive"),
        CheckConstraint("mass_kg IS NULL OR mass_kg > 0", name="mass_positive"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    lab_id: Mapped[int] = mapped_column(ForeignKey("labs.id"), index=True)
    code: Mapped[str] = mapped_column(String(64))
    sex: Mapped[Sex | None] = mapped_column(str_enum(Sex, "sex"))
    height_m: Mapped[float | None]
    mass_kg: Mapped[float | None]
    birth_year: Mapped[int | None]
    notes: Mapped[str] = mapped_column(Text, default="")
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))


class CaptureSession(CreatedAt, Base):
    """One visit of a subject to the lab (``sessions`` in the API): a date and the conditions of capture;
    ``in_reference_group`` marks it as one of the lab's reference group, whose cycles make the report's band."""

    __tablename__ = "sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    subject_id: Mapped[int] = mapped_column(ForeignKey("subjects.id"), index=True)
    date: Mapped[dt.date] = mapped_column(Date)
    condition: Mapped[str] = mapped_column(String(200), default="")
    assistive_device: Mapped[str] = mapped_column(String(200), default="")
    notes: Mapped[str] = mapped_column(Text, default="")
    in_reference_group: Mapped[bool] = mapped_column(default=False, server_default=text("false"))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))

    subject: Mapped[Subject] = relationship(lazy="joined")
