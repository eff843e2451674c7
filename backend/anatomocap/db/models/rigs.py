"""Camera rigs, their cameras, and the rigs' calibrations."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, Index, String, Text, UniqueConstraint, text
from sqlalchemy.orm import Mapped, mapped_column, relationship

from anatomocap.db.base import Base, CreatedAt, UtcDateTime, str_enum
from anatomocap.db.enums import CalibrationStatus


class Rig(CreatedAt, Base):
    """A set of cameras in a lab; ``retired_at`` set: kept for its trials, offered for no new trial or
    calibration. ``hardware_synchronised``: its cameras are triggered together (a trial's default sync choice is
    then ``none``, else ``auto``: offsets from the person's motion, docs/synchronisation.md)."""

    __tablename__ = "rigs"
    __table_args__ = (UniqueConstraint("lab_id", "name"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    lab_id: Mapped[int] = mapped_column(ForeignKey("labs.id"), index=True)
    name: Mapped[str] = mapped_column(String(120))
    description: Mapped[str] = mapped_column(Text, default="")
    retired_at: Mapped[datetime | None] = mapped_column(UtcDateTime())
    hardware_synchronised: Mapped[bool] = mapped_column(default=True, server_default=text("true"))

    cameras: Mapped[list[Camera]] = relationship(
        back_populates="rig", order_by="Camera.index", cascade="all, delete-orphan", lazy="selectin"
    )


class Camera(Base):
    """A camera of a rig; ``name`` matches calibration files and detections, ``index`` is its position."""

    __tablename__ = "cameras"
    __table_args__ = (UniqueConstraint("rig_id", "name"), UniqueConstraint("rig_id", "index"))

    id: Mapped[int] = mapped_column(primary_key=True)
    rig_id: Mapped[int] = mapped_column(ForeignKey("rigs.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(64))
    index: Mapped[int]

    rig: Mapped[Rig] = relationship(back_populates="cameras")


class Calibration(CreatedAt, Base):
    """Intrinsics and extrinsics of a rig's cameras.

    ``cameras`` is a list, in the rig's camera order, of ``{name, size_px [w, h], matrix 3×3 px, distortion,
    rotation (Rodrigues, cam_from_world), translation_m, fisheye}``; ``quality`` holds the figures of the
    procedure that produced it (reprojection RMS px, held-out wand error mm, ...); ``camera_map_path`` the
    storage key of its camera-map PNG (calibrations computed by the service). A partial unique index keeps
    at most one ``active`` calibration per rig.
    """

    __tablename__ = "calibrations"
    __table_args__ = (
        Index(
            "uq_calibrations_active_rig",
            "rig_id",
            unique=True,
            sqlite_where=text("status = 'active'"),
            postgresql_where=text("status = 'active'"),
        ),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    rig_id: Mapped[int] = mapped_column(ForeignKey("rigs.id"), index=True)
    method: Mapped[str] = mapped_column(String(32))
    status: Mapped[CalibrationStatus] = mapped_column(
        str_enum(CalibrationStatus, "calibration_status"), default=CalibrationStatus.draft
    )
    cameras: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    quality: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    source_name: Mapped[str] = mapped_column(String(255), default="")
    checksum: Mapped[str] = mapped_column(String(64))
    camera_map_path: Mapped[str | None] = mapped_column(String(512))
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    activated_at: Mapped[datetime | None] = mapped_column(UtcDateTime())
    retired_at: Mapped[datetime | None] = mapped_column(UtcDateTime())

    rig: Mapped[Rig] = relationship(lazy="joined")
