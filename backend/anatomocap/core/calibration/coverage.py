"""Which parts of each camera's image the calibration points covered, and which trial points rely on the
rest.

A lens model is only measured where calibration points fell: outside them its distortion is extrapolated (on
the MCalib wand record, the textbook k1 k2 p1 p2 [k3] fits trained on the central part of the images are off
by 8–9 mm for points outside it; docs/benchmarks.md). Each camera's image is divided into square cells
(``cells_long_side`` along the longer side); a cell is *covered* when it holds at least ``min_points``
calibration points (wand blob centres or board corners). The camera's coverage is the share of covered
cells; below ``LOW_COVERAGE_SHARE`` the calibration report warns.

A trial point is *uncovered* in a frame when at least one camera whose ray the triangulation used saw it in
an uncovered cell: that ray goes through the part of the lens the calibration did not measure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from anatomocap.core.camera import Rig
from anatomocap.core.errors import InvalidCalibration, InvalidConfig

#: Below this share of covered cells the report warns that the calibration extrapolates over much of the image.
LOW_COVERAGE_SHARE = 0.5

_COVERED, _UNCOVERED = "#", "."


@dataclass(frozen=True, eq=False)
class ImageCoverage:
    """One camera's covered image cells.

    Attributes:
        camera: camera name.
        size_px: image (width, height).
        cell_px: edge of a square cell, pixels (the last row and column may be cut by the image edge).
        covered: (rows, columns) bool, row 0 at the top of the image.
    """

    camera: str
    size_px: tuple[int, int]
    cell_px: float
    covered: np.ndarray

    @property
    def share(self) -> float:
        """Covered cells / all cells."""
        return float(self.covered.mean())

    @property
    def low(self) -> bool:
        return self.share < LOW_COVERAGE_SHARE

    def cells_of(self, points_px: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(row (N,), column (N,), inside (N,) bool)`` of pixel positions (N, 2); NaN or outside the image
        is not inside."""
        points = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
        width, height = self.size_px
        inside = (np.isfinite(points).all(axis=1) & (points[:, 0] >= -0.5) & (points[:, 1] >= -0.5)
                  & (points[:, 0] < width - 0.5) & (points[:, 1] < height - 0.5))
        safe = np.where(inside[:, None], points, 0.0) + 0.5
        rows, columns = self.covered.shape
        row = np.clip((safe[:, 1] // self.cell_px).astype(np.int64), 0, rows - 1)
        column = np.clip((safe[:, 0] // self.cell_px).astype(np.int64), 0, columns - 1)
        return row, column, inside

    def uncovered(self, points_px: np.ndarray) -> np.ndarray:
        """(N,) bool: the pixel position lies in the image, in an uncovered cell."""
        row, column, inside = self.cells_of(points_px)
        return inside & ~self.covered[row, column]

    def to_dict(self) -> dict:
        """JSON/TOML form: the grid as one string per row, ``#`` covered, ``.`` not."""
        return {"share": self.share, "cell_px": self.cell_px, "low": self.low,
                "grid": ["".join(_COVERED if c else _UNCOVERED for c in row) for row in self.covered]}

    @classmethod
    def from_dict(cls, camera: str, size_px: tuple[int, int], values: Mapping) -> ImageCoverage:
        """The inverse of ``to_dict``.

        Raises:
            InvalidCalibration: rows of different lengths, other characters, or a grid that does not tile the
                image with ``cell_px`` cells.
        """
        try:
            grid = [str(row) for row in values["grid"]]
            cell_px = float(values["cell_px"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidCalibration(f"camera {camera!r}: image coverage needs 'grid' and 'cell_px' ({exc})",
                                     camera=camera, field="image_coverage") from exc
        width, height = size_px
        shape = (int(np.ceil(height / cell_px)), int(np.ceil(width / cell_px))) if cell_px > 0 else (0, 0)
        if (len(grid), len({len(r) for r in grid} | {shape[1]})) != (shape[0], 1) or \
                set("".join(grid)) - {_COVERED, _UNCOVERED}:
            raise InvalidCalibration(f"camera {camera!r}: image coverage grid is not {shape[0]} rows of "
                                     f"{shape[1]} '#'/'.' cells for a {width}×{height} image of "
                                     f"{cell_px:g} px cells", camera=camera, field="image_coverage")
        covered = np.array([[c == _COVERED for c in row] for row in grid], dtype=bool)
        return cls(camera=camera, size_px=(int(width), int(height)), cell_px=cell_px, covered=covered)


def image_coverage(camera: str, size_px: tuple[int, int], points_px: np.ndarray, *, cells_long_side: int = 16,
                   min_points: int = 3) -> ImageCoverage:
    """The cells of one camera's image that hold at least ``min_points`` of ``points_px``.

    Args:
        camera: camera name.
        size_px: image (width, height).
        points_px: (N, 2) calibration points, pixels (OpenCV convention: pixel centres at integers); NaN rows
            and points outside the image are ignored.
        cells_long_side: cells along the image's longer side (square cells).
        min_points: points a cell needs to count as covered.

    Raises:
        InvalidConfig: ``cells_long_side`` or ``min_points`` below 1.
    """
    if cells_long_side < 1 or min_points < 1:
        raise InvalidConfig("cells_long_side and min_points must be >= 1", field="cells_long_side")
    width, height = (int(v) for v in size_px)
    cell_px = max(width, height) / cells_long_side
    shape = (int(np.ceil(height / cell_px)), int(np.ceil(width / cell_px)))
    empty = ImageCoverage(camera=camera, size_px=(width, height), cell_px=cell_px,
                          covered=np.zeros(shape, dtype=bool))
    row, column, inside = empty.cells_of(points_px)
    counts = np.zeros(shape, dtype=np.int64)
    np.add.at(counts, (row[inside], column[inside]), 1)
    return ImageCoverage(camera=camera, size_px=(width, height), cell_px=cell_px, covered=counts >= min_points)


def rig_coverage(rig: Rig, points_px: Sequence[np.ndarray], **options) -> tuple[ImageCoverage, ...]:
    """``image_coverage`` of every camera of ``rig`` from its calibration points ``points_px[c]`` (N_c, 2)."""
    if len(points_px) != len(rig):
        raise InvalidConfig(f"need one point array per camera ({len(rig)}), got {len(points_px)}",
                            field="points_px")
    return tuple(image_coverage(camera.name, camera.size_px, points, **options)
                 for camera, points in zip(rig, points_px, strict=True))


def uncovered_points(coverages: Mapping[str, ImageCoverage], camera_names: Sequence[str],
                     keypoints: np.ndarray, camera_mask: np.ndarray | None = None) -> np.ndarray:
    """Which trial points were triangulated from at least one ray through an uncovered image cell.

    Args:
        coverages: {camera name: coverage}; cameras without one count as covered (nothing is known).
        camera_names: the C cameras of ``keypoints`` (and the bits of ``camera_mask``).
        keypoints: (C, F, K, 3) detections x_px, y_px, confidence (the detections contract).
        camera_mask: (F, K) integer, bit c set when camera c's ray was used (the triangulation's diagnostics);
            None: every detection with a confidence above 0 counts as used.

    Returns:
        (F, K) bool.
    """
    keypoints = np.asarray(keypoints, dtype=np.float64)
    flags = np.zeros(keypoints.shape[1:3], dtype=bool)
    for index, name in enumerate(camera_names):
        coverage = coverages.get(name)
        if coverage is None:
            continue
        detections = keypoints[index]
        if camera_mask is None:
            used = np.isfinite(detections[..., :2]).all(axis=-1) & (np.nan_to_num(detections[..., 2]) > 0)
        else:
            used = ((np.asarray(camera_mask, dtype=np.int64) >> index) & 1).astype(bool)
        flags |= used & coverage.uncovered(detections[..., :2].reshape(-1, 2)).reshape(used.shape)
    return flags


def coverage_metadata(coverages: Sequence[ImageCoverage]) -> dict:
    """{camera: ``to_dict()``} for a calibration file's ``[metadata.image_coverage]``."""
    return {c.camera: c.to_dict() for c in coverages}


def coverage_from_metadata(rig: Rig, metadata: Mapping) -> tuple[ImageCoverage, ...]:
    """The rig's cameras' coverage from a calibration file's metadata (``coverage_metadata``); cameras the
    metadata does not name are left out (empty when it has none).

    Raises:
        InvalidCalibration: a malformed entry (``ImageCoverage.from_dict``).
    """
    values = metadata.get("image_coverage") or {}
    if not isinstance(values, Mapping):
        raise InvalidCalibration("metadata image_coverage must be a table of cameras", field="image_coverage")
    return tuple(ImageCoverage.from_dict(camera.name, camera.size_px, values[camera.name])
                 for camera in rig if camera.name in values)


def coverage_summary(uncovered: np.ndarray, points_world: np.ndarray, names: Sequence[str]) -> dict:
    """What a trial report says about its points outside the calibrated image regions.

    Args:
        uncovered: (F, K) bool, ``uncovered_points``.
        points_world: (F, K, 3) the triangulated points (NaN where none); only these count.
        names: K marker names.

    Returns:
        ``{"share_uncovered", "n_points", "n_uncovered", "per_marker": {name: share}, "definition"}``
        (shares of triangulated points; None when there are none).
    """
    triangulated = np.isfinite(np.asarray(points_world, dtype=np.float64)).all(axis=-1)
    flagged = np.asarray(uncovered, dtype=bool) & triangulated
    counts, flags = triangulated.sum(axis=0), flagged.sum(axis=0)
    total = int(counts.sum())
    return {
        "share_uncovered": float(flags.sum() / total) if total else None,
        "n_points": total, "n_uncovered": int(flags.sum()),
        "per_marker": {str(name): (float(f / n) if n else None)
                       for name, f, n in zip(names, flags, counts, strict=True)},
        "definition": "share of triangulated points with at least one ray (a detection used, confidence > 0) "
                      "through an image cell that held no calibration points",
    }
