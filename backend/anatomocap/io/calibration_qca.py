"""Qualisys calibration export (``.qca.txt``, XML) → a ``Rig``.

Each ``<camera serial=... model=... viewrotation=...>`` holds ``<fov_video left top right bottom>`` (pixels),
``<transform x y z r11 ... r33>`` and ``<intrinsic focalLengthU/V centerPointU/V radialDistortion1-3
tangentalDistortion1-2 skew ...>``. The conventions below were worked out on
``shared/data/video/pose2sim-demo/calibration/``, where ``Calib.qca.txt`` and ``Calib_qualisys.toml`` (made
from it by Pose2Sim) hold the same calibration; the reader reproduces the TOML's cameras to floating-point
rounding (tests/io/test_calibration_qca.py).

- Sub-pixel units. Focal lengths and the principal point are in 1/64 px (``sensorMaxU`` = 64 x the last
  pixel column): fx = focalLengthU / 64, fy = focalLengthV / 64.
- Crop offset. The principal point is given on the full sensor; the video image is the ``fov_video`` window,
  so cx = centerPointU / 64 - left, cy = centerPointV / 64 - top (Pose2Sim's rule; the demo has left = top
  = 0, so the offset itself is not checked by data). Image size: (right - left + 1, bottom - top + 1).
- Distortion. (k1, k2, p1, p2) = (radialDistortion1, radialDistortion2, tangentalDistortion1,
  tangentalDistortion2), plus k3 = radialDistortion3 where it is non-zero, **as written** (the default,
  ``distortion_reading="as-written"``). Pose2Sim divides them by 64 like the focal length; distortion
  coefficients are dimensionless in OpenCV's model (they multiply powers of normalised coordinates), and the
  checkerboard evidence settles it: OpenCV's k1, k2 from the demo's own board images (``calibrate board``,
  docs/benchmarks.md) are −0.051/0.149, −0.047/0.134, −0.041/0.083, −0.048/0.130 against the file's raw
  −0.046/0.140, −0.048/0.137, −0.047/0.138, −0.048/0.135 — and 64× smaller values would be ≈ 0. The
  Pose2Sim-compatible reading stays as ``distortion_reading="pose2sim"`` (it reproduces Pose2Sim's TOML, and
  so the shared demo's ``Calib_qualisys.toml``, whose distortion is therefore 64× too small).
- Pose. ``x, y, z`` is the camera centre in the world, in mm. The matrix M = [[r11, r12, r13], [r21, r22,
  r23], [r31, r32, r33]] maps world to *Qualisys* camera axes, whose y and z point opposite to OpenCV's
  (Qualisys: x right, y up, z out of the lens toward the viewer; OpenCV: x right, y down, z into the
  scene). So ``cam_from_world`` R = diag(1, -1, -1) · M and t = -R · C with C in metres (Pose2Sim: transpose
  to world_from_camera, invert, rotate by π about the camera x axis; the same matrix).
- ``viewrotation`` (a camera mounted on its side or upside down) other than 0 and a non-zero ``skew`` are
  refused: no data here shows how they combine with the values above.
- Names. The camera name is its ``serial``; ``camera_names`` maps serials to other names (the demo's TOML
  calls serial ``cam01`` ``cam_01``). Cameras keep the file's order. By default only video cameras are kept
  (``model`` naming a video camera, or ``none`` as in files Pose2Sim writes), as Pose2Sim does: marker-only
  cameras have no images to detect keypoints in.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

from anatomocap.core.camera import Camera, Rig, check_camera_count
from anatomocap.core.errors import AnatomocapError, InvalidCalibration

#: Qualisys stores focal length and principal point in 1/64 pixel.
SUBPIXELS_PER_PIXEL = 64.0

#: Readings of the file's distortion coefficients: name → divisor. ``as-written`` (the default, what the
#: checkerboard evidence supports) or ``pose2sim`` (÷ 64, as Pose2Sim converts them).
DISTORTION_READINGS = {"as-written": 1.0, "pose2sim": SUBPIXELS_PER_PIXEL}

#: OpenCV camera axes from Qualisys camera axes: y and z flip (a rotation by π about x).
OPENCV_FROM_QUALISYS_CAMERA = np.diag([1.0, -1.0, -1.0])


def _fail(source: str, problem: str, **fields) -> InvalidCalibration:
    return InvalidCalibration(f"{source}: {problem}", source=source, **fields)


def _numbers(element: ET.Element | None, keys: tuple[str, ...], what: str, serial: str,
             source: str) -> list[float]:
    if element is None:
        raise _fail(source, f"camera {serial!r} has no <{what}> element", camera=serial, field=what)
    try:
        return [float(element.attrib[key]) for key in keys]
    except KeyError as exc:
        raise _fail(source, f"camera {serial!r}: <{what}> lacks attribute {exc.args[0]!r}", camera=serial,
                    field=what) from exc
    except ValueError as exc:
        raise _fail(source, f"camera {serial!r}: <{what}> holds a value that is not a number ({exc})",
                    camera=serial, field=what) from exc


def _is_video_camera(model: str) -> bool:
    model = model.lower()
    return "video" in model or model == "none"


def _camera(element: ET.Element, name: str, distortion_divisor: float, source: str) -> Camera:
    serial = element.attrib.get("serial", "")
    view_rotation = element.attrib.get("viewrotation", "0").strip()
    if view_rotation not in ("0", "0.0", ""):
        raise _fail(source, f"camera {serial!r} has viewrotation={view_rotation}; only unrotated views are "
                            "supported", camera=serial, field="viewrotation")
    left, top, right, bottom = _numbers(element.find("fov_video"), ("left", "top", "right", "bottom"),
                                        "fov_video", serial, source)
    focal_u, focal_v, centre_u, centre_v, skew = _numbers(
        element.find("intrinsic"), ("focalLengthU", "focalLengthV", "centerPointU", "centerPointV", "skew"),
        "intrinsic", serial, source)
    if skew != 0:
        raise _fail(source, f"camera {serial!r} has skew={skew:g}; only zero skew is supported",
                    camera=serial, field="skew")
    distortion_keys = ("radialDistortion1", "radialDistortion2", "radialDistortion3", "tangentalDistortion1",
                       "tangentalDistortion2")
    k1, k2, k3, p1, p2 = _numbers(element.find("intrinsic"), distortion_keys, "intrinsic", serial, source)
    transform_keys = ("x", "y", "z", *(f"r{i}{j}" for i in "123" for j in "123"))
    values = _numbers(element.find("transform"), transform_keys, "transform", serial, source)
    centre_world = np.array(values[:3]) * 1e-3
    qualisys_from_world = np.array(values[3:]).reshape(3, 3)
    if not np.allclose(qualisys_from_world @ qualisys_from_world.T, np.eye(3), atol=1e-5) or \
            np.linalg.det(qualisys_from_world) < 0:
        raise _fail(source, f"camera {serial!r}: the transform r11..r33 is not a rotation matrix",
                    camera=serial, field="transform")
    rotation = OPENCV_FROM_QUALISYS_CAMERA @ qualisys_from_world
    distortion = np.array([k1, k2, p1, p2] + ([k3] if k3 != 0 else [])) / distortion_divisor
    matrix = np.array([[focal_u / SUBPIXELS_PER_PIXEL, 0.0, centre_u / SUBPIXELS_PER_PIXEL - left],
                       [0.0, focal_v / SUBPIXELS_PER_PIXEL, centre_v / SUBPIXELS_PER_PIXEL - top],
                       [0.0, 0.0, 1.0]])
    try:
        return Camera(name=name, size_px=(right - left + 1, bottom - top + 1), matrix=matrix,
                      distortion=distortion, rotation=cv2.Rodrigues(rotation)[0].reshape(3),
                      translation=-rotation @ centre_world)
    except AnatomocapError as exc:
        raise _fail(source, exc.detail, **exc.fields) from exc


def parse_calibration_qca(text: str | bytes, source: str = "<string>", *,
                          camera_names: Mapping[str, str] | None = None, distortion_reading: str = "as-written",
                          video_only: bool = True) -> Rig:
    """Parse a Qualisys ``.qca.txt`` calibration (see the module docstring for the conventions).

    Args:
        text: the XML document (bytes are decoded as their XML declaration says).
        source: file name used in error messages.
        camera_names: {serial: name}; serials not in it keep their serial as name.
        distortion_reading: a key of ``DISTORTION_READINGS``: the coefficients ``as-written`` (default) or
            divided by 64 as ``pose2sim`` does (then the result matches Pose2Sim's TOML).
        video_only: keep only video cameras (``model`` naming a video camera, or ``none``).

    Returns:
        The rig, cameras in file order; world frame of the Qualisys calibration, metres.

    Raises:
        InvalidCalibration: an unknown ``distortion_reading``, not XML, a ``<!DOCTYPE>``, no cameras or more
            (video) cameras than a rig may have (checked before any is built), a camera missing an element or
            attribute, a non-rotation transform, a rotated view or skew, a camera outside the limits of ``core.camera``,
            or fewer than two (video) cameras.
    """
    if distortion_reading not in DISTORTION_READINGS:
        raise _fail(source, f"unknown distortion reading {distortion_reading!r}; use one of "
                            f"{sorted(DISTORTION_READINGS)}", field="distortion_reading")
    if b"<!DOCTYPE" in (text if isinstance(text, bytes) else text.encode("utf-8", "replace")).upper():
        raise _fail(source, "a document type declaration (<!DOCTYPE ...>) is not accepted: a Qualisys export "
                            "has none, and its entities could expand without bound")
    try:
        root = ET.fromstring(text)
    except (ET.ParseError, ValueError) as exc:
        raise _fail(source, f"not a valid XML calibration file ({exc})") from exc
    elements = root.findall("cameras/camera")
    if not elements:
        raise _fail(source, "no <cameras><camera> elements: not a Qualisys calibration export")
    names = dict(camera_names or {})
    kept, left_out = [], []
    for element in elements:
        serial = element.attrib.get("serial")
        if not serial:
            raise _fail(source, "a <camera> element has no serial", field="serial")
        if video_only and not _is_video_camera(element.attrib.get("model", "")):
            left_out.append(serial)
        else:
            kept.append((element, serial))
    try:
        check_camera_count(len(kept))
    except InvalidCalibration as exc:
        raise _fail(source, exc.detail, **exc.fields) from None
    cameras = [_camera(element, names.get(serial, serial), DISTORTION_READINGS[distortion_reading], source)
               for element, serial in kept]
    try:
        return Rig(tuple(cameras))
    except InvalidCalibration as exc:
        note = f" ({len(left_out)} marker-only camera(s) left out: video_only=True)" if left_out else ""
        raise _fail(source, exc.detail + note, left_out=left_out, **exc.fields) from exc


def read_calibration_qca(path: str | os.PathLike, *, camera_names: Mapping[str, str] | None = None,
                         distortion_reading: str = "as-written", video_only: bool = True) -> Rig:
    """Read a Qualisys ``.qca.txt`` calibration. See ``parse_calibration_qca``.

    Raises:
        InvalidCalibration: the file cannot be read, or ``parse_calibration_qca``'s cases.
    """
    path = Path(path)
    try:
        document = path.read_bytes()
    except OSError as exc:
        raise InvalidCalibration(f"cannot read calibration file {path}: {exc}", source=str(path)) from exc
    return parse_calibration_qca(document, source=str(path), camera_names=camera_names,
                                 distortion_reading=distortion_reading, video_only=video_only)
