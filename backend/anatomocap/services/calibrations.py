"""Calibrations: uploaded as drafts, reviewed, activated (one per rig), retired.

A calibration's cameras are kept in the database as JSON (see ``db.models.Calibration``), in the rig's
camera order, so a trial's calibration is self-contained and can be written back out as a TOML file.
"""

from __future__ import annotations

import hashlib
import tomllib
from collections.abc import Sequence
from dataclasses import replace
from datetime import datetime
from typing import Any

from sqlalchemy import exists, select
from sqlalchemy.orm import Session

from anatomocap.core.calibration.coverage import ImageCoverage, coverage_from_metadata
from anatomocap.core.calibration.quality import board_report, coverage_notes
from anatomocap.core.camera import Camera as CoreCamera
from anatomocap.core.camera import Rig as CoreRig
from anatomocap.core.camera import matching_camera_name
from anatomocap.core.errors import InvalidCalibration
from anatomocap.db.enums import CalibrationStatus, Role
from anatomocap.db.models import Calibration, Camera, Rig, Trial
from anatomocap.io.calibration_qca import parse_calibration_qca
from anatomocap.io.calibration_report import plot_camera_map
from anatomocap.io.calibration_toml import calibration_toml_text, parse_calibration_toml
from anatomocap.services import audit
from anatomocap.services.common import Actor, Page, conflict_on_integrity, narrowed, one_or_not_found, paginate, scoped
from anatomocap.services.errors import Conflict
from anatomocap.services.rigs import check_not_retired, get_rig, validate_camera_names
from anatomocap.services.storage import Storage

#: Suffixes of the calibration files the service imports (the file's name decides its format).
QCA_SUFFIXES = (".qca.txt", ".qca")


def camera_parameters(camera: CoreCamera, file_name: str | None = None) -> dict[str, Any]:
    """One camera as stored: pixels, metres, Rodrigues ``cam_from_world`` (ALGORITHMS.md §1); ``file_name``
    where the file named the rig's camera otherwise (``check_camera_names``)."""
    return {
        "name": camera.name,
        "size_px": list(camera.size_px),
        "matrix": camera.matrix.tolist(),
        "distortion": camera.distortion.tolist(),
        "rotation": camera.rotation.tolist(),
        "translation_m": camera.translation.tolist(),
        "fisheye": camera.fisheye,
        **({"file_name": file_name} if file_name not in (None, camera.name) else {}),
    }


def core_rig(calibration: Calibration) -> CoreRig:
    """The calibration as the core's ``Rig``, cameras in the rig's order."""
    return CoreRig(tuple(
        CoreCamera(name=c["name"], size_px=tuple(c["size_px"]), matrix=c["matrix"],
                   distortion=c["distortion"], rotation=c["rotation"], translation=c["translation_m"],
                   fisheye=c["fisheye"])
        for c in calibration.cameras
    ))


def check_camera_names(expected: Sequence[str], names: Sequence[str], source: str, *, rig_name: str,
                       rig_id: int) -> dict[str, str]:
    """{name in the file: rig camera}: each of ``names`` matched to one of the rig's cameras ``expected`` the
    way ``detect`` matches video names (:func:`anatomocap.core.camera.matching_camera_name`: the same name, or
    the only one that is the same without case and punctuation, ``cam_01`` → ``cam01``), in any order; the
    names themselves when the rig has no cameras yet.

    Raises:
        InvalidCalibration: a rig camera no name matches (``missing``), a name that matches none
            (``unexpected``), or two names for one rig camera (``ambiguous``).
    """
    if not expected:
        return {name: name for name in names}
    mapping = {name: camera for name in names if (camera := matching_camera_name(name, expected)) is not None}
    missing = sorted(set(expected) - set(mapping.values()))
    unexpected = sorted(set(names) - set(mapping))
    ambiguous = sorted(name for name, camera in mapping.items() if list(mapping.values()).count(camera) > 1)
    if missing or unexpected or ambiguous:
        detail = f"missing {missing}, not in the rig {unexpected}"
        if ambiguous:
            detail += f", naming one rig camera twice {ambiguous}"
        raise InvalidCalibration(
            f"{source}: cameras do not match rig {rig_name!r} ({detail}; names match without case and "
            f"punctuation, e.g. cam_01 = cam01)",
            source=source, rig_id=rig_id, missing=missing, unexpected=unexpected, ambiguous=ambiguous,
        )
    return mapping


def match_rig(rig: Rig, parsed: CoreRig, source: str) -> list[tuple[CoreCamera, str]]:
    """The parsed cameras renamed to the rig's cameras and in the rig's order, each with its name in the file
    (``check_camera_names``); a rig without cameras takes the file's, if they are valid camera names
    (:func:`anatomocap.services.rigs.validate_camera_names`).

    Raises:
        InvalidCalibration: the file's camera names do not match the rig's.
        InvalidInput: a rig without cameras and names it cannot have.
    """
    mapping = check_camera_names([c.name for c in rig.cameras], parsed.names, source, rig_name=rig.name,
                                 rig_id=rig.id)
    if not rig.cameras:
        validate_camera_names(parsed.names)
        rig.cameras.extend(Camera(name=name, index=i) for i, name in enumerate(parsed.names))
        return [(camera, camera.name) for camera in parsed]
    file_name = {camera: name for name, camera in mapping.items()}
    return [(replace(parsed[file_name[c.name]], name=c.name), file_name[c.name]) for c in rig.cameras]


def renamed_quality(quality: dict[str, Any], cameras: Sequence[tuple[CoreCamera, str]]) -> dict[str, Any]:
    """``quality`` with its ``cameras[].name`` (the file's names) turned into the rig's (``match_rig``'s
    pairs), so that its per-camera figures follow the stored cameras."""
    renamed = {file_name: camera.name for camera, file_name in cameras}
    entries = [{**entry, "name": renamed.get(entry.get("name"), entry.get("name"))}
               for entry in quality.get("cameras", [])]
    return {**quality, "cameras": entries} if "cameras" in quality else quality


def parse_calibration_file(data: bytes, source: str) -> tuple[CoreRig, str, dict[str, Any]]:
    """(cameras as the file names them, method, recorded quality) of an imported file: Qualisys ``.qca.txt``
    (``io.calibration_qca``; method ``qca-import``, no quality recorded) or else Pose2Sim/anipose TOML
    (``toml-import``; its ``[metadata]``'s figures, ``recorded_quality``), by ``source``'s suffix.

    Raises:
        InvalidCalibration: not UTF-8 (TOML), not TOML or XML, or a bad camera.
    """
    if source.lower().endswith(QCA_SUFFIXES):
        return parse_calibration_qca(data, source=source), "qca-import", {}
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidCalibration(f"{source}: not UTF-8 text (byte {exc.start})", source=source) from exc
    parsed = parse_calibration_toml(text, source=source)
    return parsed, "toml-import", recorded_quality(parsed, text)


def create_from_file(db: Session, actor: Actor, *, rig_id: int, data: bytes, source: str) -> Calibration:
    """A draft calibration of a rig from an imported file (``parse_calibration_file``): its cameras matched
    to the rig's (``match_rig``), stored under the rig's names with the file's where they differ. Nothing is
    stored on failure.

    Args:
        source: the file's display name (already stripped of any client path), used in messages; its suffix
            picks the format.

    Raises:
        NotFound: the rig is not the actor's lab's.
        Conflict: the rig is retired (``rig-retired``).
        InvalidCalibration: not a readable file, a bad camera, or cameras that do not match the rig.
        PermissionDenied: a clinician's file would set the cameras of a rig without cameras (only lab
            managers and admins set a rig's cameras, as ``PUT /rigs/{id}/cameras``).
        InvalidInput: camera names a rig cannot have (``invalid-camera-name``).
    """
    rig = get_rig(db, actor, rig_id)
    check_not_retired(rig)
    if not rig.cameras:
        actor.require(Role.admin, Role.lab_manager)
    parsed, method, quality = parse_calibration_file(data, source)
    cameras = match_rig(rig, parsed, source)
    calibration = Calibration(rig=rig, method=method, status=CalibrationStatus.draft,
                              cameras=[camera_parameters(c, file_name) for c, file_name in cameras],
                              quality=renamed_quality(quality, cameras), source_name=source,
                              checksum=hashlib.sha256(data).hexdigest(), created_by_id=actor.user_id)
    db.add(calibration)
    db.flush()
    audit.record(db, actor, "create", "calibration", calibration.id, rig.lab_id, rig_id=rig.id,
                 source=source, checksum=calibration.checksum,
                 renamed={f: c.name for c, f in cameras if f != c.name})
    db.commit()
    return calibration


def _visible(actor: Actor):
    return scoped(select(Calibration).join(Calibration.rig), actor, Rig.lab_id)


def get_calibration(db: Session, actor: Actor, calibration_id: int) -> Calibration:
    return one_or_not_found(db, _visible(actor).where(Calibration.id == calibration_id), "calibration",
                            calibration_id)


def list_calibrations(db: Session, actor: Actor, *, rig_id: int | None, status: CalibrationStatus | None,
                      limit: int, offset: int) -> Page[Calibration]:
    """Calibrations newest first, filtered by rig and status."""
    statement = narrowed(_visible(actor), {Calibration.rig_id: rig_id, Calibration.status: status})
    return paginate(db, statement.order_by(Calibration.id.desc()), limit, offset)


def activate(db: Session, actor: Actor, calibration_id: int, now: datetime) -> Calibration:
    """Make the calibration its rig's active one; the previous active one is retired in the same
    transaction. Activating the active one changes nothing. The database's partial unique index turns a
    concurrent activation into ``Conflict`` rather than two active calibrations."""
    actor.require(Role.admin, Role.lab_manager)
    calibration = get_calibration(db, actor, calibration_id)
    if calibration.status is CalibrationStatus.active:
        return calibration
    db.scalar(select(Rig.id).where(Rig.id == calibration.rig_id).with_for_update())
    rig_id = calibration.rig_id
    concurrent = f"another calibration of rig {rig_id} was activated at the same time; retry"
    with conflict_on_integrity(db, concurrent, problem_type="concurrent-activation", rig_id=rig_id):
        previous = db.scalar(select(Calibration).where(Calibration.rig_id == calibration.rig_id,
                                                       Calibration.status == CalibrationStatus.active))
        if previous is not None:
            previous.status = CalibrationStatus.retired
            previous.retired_at = now
            audit.record(db, actor, "retire", "calibration", previous.id, calibration.rig.lab_id,
                         rig_id=calibration.rig_id, replaced_by=calibration.id)
            db.flush()
        calibration.status = CalibrationStatus.active
        calibration.activated_at = now
        calibration.retired_at = None
        audit.record(db, actor, "activate", "calibration", calibration.id, calibration.rig.lab_id,
                     rig_id=calibration.rig_id, replaces=previous.id if previous else None)
        db.commit()
    return calibration


def retire(db: Session, actor: Actor, calibration_id: int, now: datetime) -> Calibration:
    """Retire a draft or active calibration (the rig then has no active one until another is activated)."""
    actor.require(Role.admin, Role.lab_manager)
    calibration = get_calibration(db, actor, calibration_id)
    if calibration.status is not CalibrationStatus.retired:
        calibration.status = CalibrationStatus.retired
        calibration.retired_at = now
        audit.record(db, actor, "retire", "calibration", calibration.id, calibration.rig.lab_id,
                     rig_id=calibration.rig_id)
        db.commit()
    return calibration


def delete_draft(db: Session, storage: Storage, actor: Actor, calibration_id: int) -> None:
    """Delete a draft (never active, so no trial uses it) and its camera map. Raises ``Conflict``
    (``not-draft``) otherwise."""
    actor.require(Role.admin, Role.lab_manager)
    calibration = get_calibration(db, actor, calibration_id)
    used = db.scalar(select(exists().where(Trial.calibration_id == calibration.id)))
    if calibration.status is not CalibrationStatus.draft or used:
        raise Conflict(f"calibration {calibration.id} is {calibration.status.value}; only drafts are deleted",
                       problem_type="not-draft", calibration_status=calibration.status.value)
    audit.record(db, actor, "delete", "calibration", calibration.id, calibration.rig.lab_id,
                 rig_id=calibration.rig_id)
    camera_map = calibration.camera_map_path
    db.delete(calibration)
    db.commit()
    if camera_map:
        storage.delete(camera_map)


def calibration_toml(calibration: Calibration) -> str:
    """The calibration as Pose2Sim/anipose TOML text."""
    return calibration_toml_text(core_rig(calibration), metadata={"calibration_id": calibration.id,
                                                                  "status": calibration.status.value})


def recorded_quality(rig: CoreRig, text: str) -> dict[str, Any]:
    """What an imported TOML's ``[metadata]`` says about its cameras, in the report's layout: ``cameras[]``
    with ``time_offset_s`` and ``image_coverage`` (as ``calibrate mocap``/``board`` write them), and the
    metadata itself; {} when it records neither.

    Raises:
        InvalidCalibration: a malformed ``image_coverage`` entry.
    """
    metadata = tomllib.loads(text).get("metadata", {})
    if not isinstance(metadata, dict) or not ({"time_offsets_s", "image_coverage"} & set(metadata)):
        return {}
    coverages = {c.camera: c for c in coverage_from_metadata(rig, metadata)}
    offsets = metadata.get("time_offsets_s") or {}
    return {"cameras": [{"name": camera.name, "time_offset_s": float(offsets.get(camera.name, 0.0)),
                         "image_coverage": (coverages[camera.name].to_dict() if camera.name in coverages
                                            else None)} for camera in rig],
            "notes": coverage_notes(tuple(coverages.values())), "metadata": metadata}


def recorded_timing_and_coverage(rig: CoreRig, quality: dict[str, Any]) -> tuple[dict[str, float],
                                                                               dict[str, ImageCoverage]]:
    """The cameras' fitted exposure offsets ({name: s}) and image coverage ({name: ``ImageCoverage``}) as a
    calibration's report recorded them (``quality.cameras[]``); none for an imported file."""
    recorded = {c.get("name"): c for c in (quality or {}).get("cameras", [])}
    offsets = {name: float(c.get("time_offset_s") or 0.0) for name, c in recorded.items()}
    coverages = {camera.name: ImageCoverage.from_dict(camera.name, camera.size_px,
                                                      recorded[camera.name]["image_coverage"])
                 for camera in rig if (recorded.get(camera.name) or {}).get("image_coverage")}
    return offsets, coverages


def image_coverage(calibration: Calibration) -> tuple[ImageCoverage, ...]:
    """Each camera's covered image cells as the calibration's report recorded them; empty when it has none."""
    return tuple(recorded_timing_and_coverage(core_rig(calibration), calibration.quality)[1].values())


def camera_map_png(calibration: Calibration) -> bytes:
    """The cameras from above (``io.calibration_report.plot_camera_map``) drawn from the calibration's
    extrinsics alone: the map of a calibration that has no stored one (an imported file)."""
    return plot_camera_map(board_report(core_rig(calibration), {}, {}, None))
