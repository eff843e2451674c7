"""Pose2Sim / anipose calibration TOML: one table per camera (ALGORITHMS.md §1).

Each camera table has ``name``, ``size`` [w, h] px, ``matrix`` (3×3), ``distortions`` (k1, k2, p1, p2[, k3]),
``rotation`` (Rodrigues, cam_from_world), ``translation`` (metres), ``fisheye``. A ``[metadata]`` table, if
present, is kept as metadata and is not a camera.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import tomli_w

from anatomocap.core.camera import Camera, Rig, check_camera_count
from anatomocap.core.errors import AnatomocapError, InvalidCalibration
from anatomocap.io._files import atomic_path

_REQUIRED = ("size", "matrix", "distortions", "rotation", "translation")


def parse_calibration_toml(text: str, source: str = "<string>") -> Rig:
    """Parse calibration TOML text into a rig, cameras in file order.

    Raises:
        InvalidCalibration: not TOML (or nested too deeply to parse), more camera tables than a rig may have
            (checked before any camera is built), a camera table missing a field, a camera outside the
            limits of ``core.camera``, fewer than two cameras.
    """
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidCalibration(f"{source}: not a valid TOML file ({exc})", source=source) from exc
    except RecursionError as exc:
        raise InvalidCalibration(f"{source}: the TOML is nested too deeply", source=source) from exc
    tables = {key: table for key, table in document.items() if key != "metadata" and isinstance(table, dict)}
    try:
        check_camera_count(len(tables))
    except InvalidCalibration as exc:
        raise InvalidCalibration(f"{source}: {exc.detail}", source=source, **exc.fields) from None
    cameras = []
    for key, table in tables.items():
        missing = [f for f in _REQUIRED if f not in table]
        if missing:
            raise InvalidCalibration(f"{source}: camera table [{key}] lacks {missing}", source=source,
                                     camera=key, missing=missing)
        try:
            cameras.append(Camera(
                name=str(table.get("name", key)),
                size_px=tuple(table["size"]),
                matrix=table["matrix"],
                distortion=table["distortions"],
                rotation=table["rotation"],
                translation=table["translation"],
                fisheye=bool(table.get("fisheye", False)),
            ))
        except AnatomocapError as exc:
            raise InvalidCalibration(f"{source}: {exc.detail}", source=source, **exc.fields) from exc
        except (TypeError, ValueError) as exc:
            raise InvalidCalibration(f"{source}: camera table [{key}] has malformed values ({exc})",
                                     source=source, camera=key) from exc
    try:
        return Rig(tuple(cameras))
    except InvalidCalibration as exc:
        raise InvalidCalibration(f"{source}: {exc.detail}", source=source, **exc.fields) from exc


def read_calibration_toml(path: str | os.PathLike) -> Rig:
    """Read a Pose2Sim/anipose calibration file. See ``parse_calibration_toml``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidCalibration(f"cannot read calibration file {path}: {exc}", source=str(path)) from exc
    return parse_calibration_toml(text, source=str(path))


def calibration_toml_text(rig: Rig, metadata: dict | None = None) -> str:
    """Serialise a rig as Pose2Sim/anipose TOML text."""
    document: dict = {}
    for camera in rig:
        document[camera.name] = {
            "name": camera.name,
            "size": [float(camera.size_px[0]), float(camera.size_px[1])],
            "matrix": camera.matrix.tolist(),
            "distortions": camera.distortion.tolist(),
            "rotation": camera.rotation.tolist(),
            "translation": camera.translation.tolist(),
            "fisheye": bool(camera.fisheye),
        }
    document["metadata"] = {"adjusted": False, "error": 0.0, **(metadata or {})}
    return tomli_w.dumps(document)


def write_calibration_toml(rig: Rig, path: str | os.PathLike, metadata: dict | None = None) -> None:
    """Write a rig as Pose2Sim/anipose TOML, atomically."""
    text = calibration_toml_text(rig, metadata)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
