"""All models, importable from one place (Alembic's ``target_metadata`` is ``Base.metadata``)."""

from anatomocap.db.base import Base
from anatomocap.db.models.accounts import ApiToken, AuditLog, BrowserSession, Lab, User
from anatomocap.db.models.agents import Agent, AgentCommand, TrialCapture
from anatomocap.db.models.review import ViewerState
from anatomocap.db.models.rigs import Calibration, Camera, Rig
from anatomocap.db.models.subjects import CaptureSession, Subject
from anatomocap.db.models.trials import Artifact, DetectorModel, Job, Trial, Upload, Video

__all__ = [
    "Agent", "AgentCommand", "ApiToken", "Artifact", "AuditLog", "Base", "BrowserSession", "Calibration", "Camera",
    "CaptureSession", "DetectorModel", "Job", "Lab", "Rig", "Subject", "Trial", "TrialCapture", "Upload", "User",
    "Video", "ViewerState",
]
