"""Detector models: Keypoint R-CNN checkpoints a lab registers (uploaded, or made by a training job) and chooses
for its trials (``detector=model:<id>`` when processing, see ``services.jobs``).

A model is registered only after its file has been validated as a 67-keypoint checkpoint of this project
(:func:`anatomocap.io.keypoint_checkpoint.load_checkpoint`: format, keypoint names, weights that fit the
architecture); its SHA-256 is stored and checked again wherever the file is used. The file is stored under a
key the service makes (``detector-models/<random>.pt``) and is visible only once the database row exists:
a rejected file leaves nothing behind. Lab managers and admins register and enable/disable; every lab member
lists the lab's models and the bundled ones (``lab_id`` NULL, registered by an admin).
"""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import or_, select
from sqlalchemy.orm import Session

from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.db.enums import Role
from anatomocap.db.models import DetectorModel
from anatomocap.io._archive import DEFAULT_MAX_CHECKPOINT_BYTES
from anatomocap.io.keypoint_checkpoint import load_checkpoint
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, conflict_on_integrity, paginate
from anatomocap.services.errors import Conflict, InvalidInput, NotFound
from anatomocap.services.labs import get_lab
from anatomocap.services.storage import PendingObject, Storage, new_key

KIND = "keypoint-rcnn"
KEY_PREFIX = "detector-models"
_COPY_BYTES = 1 << 20


def _visible(actor: Actor):
    statement = select(DetectorModel)
    if actor.is_admin:
        return statement
    return statement.where(or_(DetectorModel.lab_id == actor.lab_id, DetectorModel.lab_id.is_(None)))


def get_model(db: Session, actor: Actor, model_id: int) -> DetectorModel:
    """A model the actor may see (another lab's id is not found)."""
    model = db.scalar(_visible(actor).where(DetectorModel.id == model_id))
    if model is None:
        raise NotFound("detector model", model_id)
    return model


def list_models(db: Session, actor: Actor, *, enabled: bool | None, limit: int, offset: int) -> Page[DetectorModel]:
    """The actor's lab's models and the bundled ones, newest first."""
    statement = _visible(actor)
    if enabled is not None:
        statement = statement.where(DetectorModel.is_enabled.is_(enabled))
    return paginate(db, statement.order_by(DetectorModel.id.desc()), limit, offset)


def check_registration(db: Session, actor: Actor | None, name: str, lab_id: int | None) -> int | None:
    """The lab a new model goes to, after the checks that need no file (role, lab, name).

    ``actor`` None is the service itself (a training job's result): ``lab_id`` is taken as given. Otherwise
    managers register in their own lab; admins name a lab or none (a bundled model for every lab).

    Raises:
        PermissionDenied: a clinician. NotFound: another lab. InvalidInput: an empty name.
        Conflict: the lab has a model of that name.
    """
    if not name.strip():
        raise InvalidInput("a detector model needs a name", field="name")
    if actor is not None:
        actor.require(Role.admin, Role.lab_manager)
        if not actor.is_admin:
            if lab_id not in (None, actor.lab_id):
                raise NotFound("lab", lab_id)
            lab_id = actor.lab_id
        elif lab_id is not None:
            get_lab(db, actor, lab_id)
    same = select(DetectorModel.id).where(DetectorModel.name == name.strip())
    same = same.where(DetectorModel.lab_id.is_(None) if lab_id is None else DetectorModel.lab_id == lab_id)
    if db.scalar(same) is not None:
        raise Conflict(f"a detector model named {name.strip()!r} exists in this lab", field="name",
                       name=name.strip())
    return lab_id


def register_pending(db: Session, storage: Storage, actor: Actor | None, pending: PendingObject, *, name: str,
                     lab_id: int | None, display_name: str, created_by_id: int | None = None,
                     max_unpacked_bytes: int = DEFAULT_MAX_CHECKPOINT_BYTES) -> DetectorModel:
    """Validate the checkpoint being written to ``pending``, then store and register it in one go.

    Raises:
        InvalidCheckpoint: not a 67-keypoint checkpoint of this project (not a zip, more than
            ``max_unpacked_bytes`` unpacked, format, keypoints, weights); the
            pending object is then left for its writer to abort.
        Conflict, PermissionDenied, NotFound, InvalidInput: see :func:`check_registration`.
    """
    lab = check_registration(db, actor, name, lab_id)
    loaded = load_checkpoint(pending.local_path, keypoint_names=KEYPOINTS67, max_unpacked_bytes=max_unpacked_bytes)
    stored = pending.commit()
    try:
        model = DetectorModel(lab_id=lab, name=name.strip(), kind=KIND, keypoint_names=list(loaded.keypoint_names),
                              path=stored.key, checksum=loaded.sha256, is_enabled=True,
                              created_by_id=actor.user_id if actor is not None else created_by_id)
        with conflict_on_integrity(db, f"a detector model named {name.strip()!r} exists in this lab",
                                   field="name", name=name.strip()):
            db.add(model)
            db.flush()
            audit.record(db, actor, "create", "detector_model", model.id, lab, source=display_name,
                         checksum=loaded.sha256, meta={k: v for k, v in loaded.meta.items()
                                                       if k in ("preset", "iteration", "simulated", "dataset")})
            db.commit()
    except BaseException:
        storage.delete(stored.key)
        raise
    return model


def register_file(db: Session, storage: Storage, actor: Actor | None, path: Path, *, name: str,
                  lab_id: int | None, created_by_id: int | None = None) -> DetectorModel:
    """Register a local checkpoint file (a training job's result); see :func:`register_pending`."""
    with storage.create(new_key(KEY_PREFIX, ".pt")) as pending, open(path, "rb") as f:
        for block in iter(lambda: f.read(_COPY_BYTES), b""):
            pending.write(block)
        return register_pending(db, storage, actor, pending, name=name, lab_id=lab_id, display_name=path.name,
                                created_by_id=created_by_id)


def set_enabled(db: Session, actor: Actor, model_id: int, enabled: bool) -> DetectorModel:
    """Enable or disable a model of the actor's lab (admins: any, including bundled ones). A disabled model
    cannot be chosen for new jobs, and queued jobs pinned to it fail with ``inputs-changed``."""
    actor.require(Role.admin, Role.lab_manager)
    model = get_model(db, actor, model_id)
    if model.lab_id is None and not actor.is_admin:
        raise NotFound("detector model", model_id)
    if model.is_enabled != enabled:
        model.is_enabled = enabled
        audit.record(db, actor, "enable" if enabled else "disable", "detector_model", model.id, model.lab_id)
        db.commit()
    return model
