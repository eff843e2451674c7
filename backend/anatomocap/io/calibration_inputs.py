"""Calibration inputs on disk: the wand ``.npz``, wand videos + a mocap file, board images or videos.

Wand ``.npz`` contract (the layout of ``shared/data/calibration/mcalib-benchmark-first60s/wand.npz``):

- ``centroids_px`` float (F, C, 2): blob centre per video frame and camera, pixels, NaN where not seen;
- ``mocap_marker_mm`` float (M, 3): the marker's mocap trajectory, mm, in the mocap frame;
- ``camera_ids`` str (C,): camera names (they become the calibration's camera names);
- ``image_size_px`` int (2,) or (C, 2): image (width, height);
- ``frame_period_s``, ``trigger_to_exposure_start_s``, ``exposure_s``: scalars, seconds;
- ``mocap_rate_hz`` scalar: mocap sample i is at ``i / mocap_rate_hz`` s on the clock where video frame 0's
  trigger is at 0 s; or, instead, ``mocap_time_s`` float (M,) on that clock.

Videos: one file per camera in a folder (``.mp4 .avi .mkv .mov``), the camera named by the file's stem; a
folder of images per camera is read in name order. Frames are decoded to grey, streamed (a 60 s video at
1920×1200 is 7 GB of pixels).
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from anatomocap.core.calibration.mocap import WandRecording
from anatomocap.core.errors import CalibrationFailed, InvalidTrajectories
from anatomocap.io._archive import DEFAULT_MAX_UNPACKED_BYTES, ArchiveRefused, check_npz
from anatomocap.io._files import atomic_path
from anatomocap.io.ground_truth import READERS

VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")

_REQUIRED = ("centroids_px", "mocap_marker_mm", "camera_ids", "image_size_px", "frame_period_s",
             "trigger_to_exposure_start_s", "exposure_s")


def read_wand_npz(path: str | os.PathLike, *, max_unpacked_bytes: int = DEFAULT_MAX_UNPACKED_BYTES) -> WandRecording:
    """Read a wand recording (contract in the module docstring); mm become metres.

    The arrays' headers are checked first: nothing is decompressed unless the file unpacks to at most
    ``max_unpacked_bytes`` (:func:`anatomocap.io._archive.check_npz`).

    Raises:
        CalibrationFailed: not a readable ``.npz``, over the unpacked-size budget, a missing array, neither
            ``mocap_rate_hz`` nor ``mocap_time_s``, or shapes that do not fit together.
    """
    path = Path(path)
    try:
        check_npz(path, max_unpacked_bytes=max_unpacked_bytes)
    except ArchiveRefused as exc:
        raise CalibrationFailed(f"{path}: not a readable .npz file ({exc})", source=str(path), **exc.fields) from exc
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise CalibrationFailed(f"{path}: not a readable .npz file ({exc})", source=str(path)) from exc
    missing = [key for key in _REQUIRED if key not in arrays]
    if "mocap_rate_hz" not in arrays and "mocap_time_s" not in arrays:
        missing.append("mocap_rate_hz or mocap_time_s")
    if missing:
        raise CalibrationFailed(f"{path}: the wand file lacks {missing}", source=str(path), missing=missing)
    points_m = np.asarray(arrays["mocap_marker_mm"], dtype=np.float64) / 1000.0
    if "mocap_time_s" in arrays:
        times = np.asarray(arrays["mocap_time_s"], dtype=np.float64)
    else:
        rate = float(arrays["mocap_rate_hz"])
        if not rate > 0:
            raise CalibrationFailed(f"{path}: mocap_rate_hz must be positive, got {rate}", source=str(path))
        times = np.arange(points_m.shape[0]) / rate
    try:
        return WandRecording(
            camera_names=tuple(str(n) for n in np.asarray(arrays["camera_ids"]).reshape(-1)),
            image_sizes_px=tuple(map(tuple, np.asarray(arrays["image_size_px"]).reshape(-1, 2))),
            centroids_px=arrays["centroids_px"], mocap_points_world=points_m, mocap_time_s=times,
            frame_period_s=float(arrays["frame_period_s"]),
            trigger_delay_s=float(arrays["trigger_to_exposure_start_s"]),
            exposure_s=float(arrays["exposure_s"]), metadata={"source": str(path)})
    except CalibrationFailed as exc:
        raise CalibrationFailed(f"{path}: {exc.detail}", source=str(path), **exc.fields) from exc


def write_wand_npz(recording: WandRecording, path: str | os.PathLike) -> None:
    """Write a wand recording in the ``.npz`` contract (metres become mm; times as ``mocap_time_s``)."""
    with atomic_path(Path(path)) as tmp:
        with open(tmp, "wb") as handle:
            np.savez_compressed(
                handle, centroids_px=recording.centroids_px,
                mocap_marker_mm=recording.mocap_points_world * 1000.0, mocap_time_s=recording.mocap_time_s,
                camera_ids=np.array(recording.camera_names),
                image_size_px=np.array(recording.image_sizes_px), frame_period_s=recording.frame_period_s,
                trigger_to_exposure_start_s=recording.trigger_delay_s, exposure_s=recording.exposure_s)


def read_mocap_marker(path: str | os.PathLike,
                      marker: str | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """One marker's trajectory from a Qualisys ``.tsv``, ``.c3d`` or ``.trc`` file.

    Args:
        path: the mocap file.
        marker: the marker's label; may be omitted when the file has a single marker.

    Returns:
        ``(points_world (M, 3) metres, time_s (M,), label)``; times as the file gives them.

    Raises:
        CalibrationFailed: an unsupported suffix, an unreadable file, an unknown label, or several markers
            without ``marker``.
    """
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise CalibrationFailed(f"{path}: unsupported mocap format {path.suffix!r}; expected one of "
                                f"{sorted(READERS)}", source=str(path))
    try:
        trajectories = reader(path)
    except InvalidTrajectories as exc:
        raise CalibrationFailed(exc.detail, source=str(path)) from exc
    names = trajectories.names
    if marker is None:
        if len(names) != 1:
            raise CalibrationFailed(f"{path}: {len(names)} markers {list(names)[:10]}; name the wand marker",
                                    source=str(path), markers=list(names))
        marker = names[0]
    if marker not in names:
        raise CalibrationFailed(f"{path}: no marker {marker!r} (markers: {list(names)[:10]})",
                                source=str(path), markers=list(names))
    return trajectories.marker(marker), trajectories.time_s, marker


def camera_media(folder: str | os.PathLike) -> dict[str, Path]:
    """{camera name: video file or image folder} of a folder: videos named by their stem, image folders by
    their name; sorted by name.

    Raises:
        CalibrationFailed: the folder does not exist or holds no video and no image folder.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise CalibrationFailed(f"{folder} is not a folder", source=str(folder))
    media = {}
    for entry in sorted(folder.iterdir()):
        if entry.is_file() and entry.suffix.lower() in VIDEO_SUFFIXES:
            media[entry.stem] = entry
        elif entry.is_dir() and any(p.suffix.lower() in IMAGE_SUFFIXES for p in entry.iterdir()):
            media[entry.name] = entry
    if not media:
        raise CalibrationFailed(f"{folder}: no video ({', '.join(VIDEO_SUFFIXES)}) and no image folder",
                                source=str(folder))
    return media


def _images(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


def iter_frames(source: str | os.PathLike, every: int = 1) -> Iterator[np.ndarray]:
    """Grey frames (H, W) uint8 of a video file or an image folder, every ``every``-th one.

    Raises:
        CalibrationFailed: the video cannot be opened or an image cannot be read.
    """
    source = Path(source)
    if source.is_dir():
        for index, image_path in enumerate(_images(source)):
            if index % every:
                continue
            image = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
            if image is None:
                raise CalibrationFailed(f"cannot read image {image_path}", source=str(image_path))
            yield image
        return
    capture = cv2.VideoCapture(str(source))
    if not capture.isOpened():
        raise CalibrationFailed(f"cannot open video {source}", source=str(source))
    try:
        index = 0
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            if index % every == 0:
                yield frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            index += 1
    finally:
        capture.release()


def frame_names(source: str | os.PathLike, every: int = 1) -> list[str]:
    """A label per frame ``iter_frames`` yields: the image file name, or ``frame N`` of a video."""
    source = Path(source)
    if source.is_dir():
        return [p.name for p in _images(source)][::every]
    capture = cv2.VideoCapture(str(source))
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) if capture.isOpened() else 0
    capture.release()
    return [f"frame {i}" for i in range(0, count, every)]


def image_size(source: str | os.PathLike) -> tuple[int, int]:
    """(width, height) of the first frame.

    Raises:
        CalibrationFailed: no frame.
    """
    for frame in iter_frames(source):
        return int(frame.shape[1]), int(frame.shape[0])
    raise CalibrationFailed(f"{source}: no frames", source=str(source))
