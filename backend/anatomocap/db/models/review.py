"""What each user's 3D view of a trial shows, shared by the API processes and the viewer process."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, Boolean, ForeignKey, Integer
from sqlalchemy.orm import Mapped, mapped_column

from anatomocap.db.base import Base, UtcDateTime, utcnow


class ViewerState(Base):
    """One user's review of one trial in the 3D viewer.

    The review page writes ``frame``, ``selected`` and ``show_ground_truth`` through any API process
    (``PUT /trials/{id}/viewer/state``), which counts ``version`` up; the viewer process follows ``version``
    and redraws its clients of this user and trial. A click in the 3D view writes the new selection to
    ``selected`` and counts ``picks`` (and ``version``) up; the page adopts ``selected`` when ``picks`` grew.
    ``viewers`` is how many 3D views of the trial this user has open, kept by the viewer (set to 0 when it
    starts).
    """

    __tablename__ = "viewer_states"

    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), primary_key=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id", ondelete="CASCADE"), primary_key=True,
                                          index=True)
    frame: Mapped[int] = mapped_column(Integer, default=0)
    selected: Mapped[list[str]] = mapped_column(JSON, default=list)
    show_ground_truth: Mapped[bool] = mapped_column(Boolean, default=True)
    version: Mapped[int] = mapped_column(Integer, default=0)
    picks: Mapped[int] = mapped_column(Integer, default=0)
    viewers: Mapped[int] = mapped_column(Integer, default=0)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime(), default=utcnow, onupdate=utcnow)
