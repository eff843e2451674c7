"""Calibration reports on disk: ``calibration_report.json``, ``camera_map.png`` (the paper's Fig. 4: the
cameras seen from above), ``coverage.png`` (each camera's image cells the calibration points covered), and the
``[metadata]`` of a calibration TOML that a report reads back.

The coverage picture has one panel per camera: its image (top row at the top), covered cells shaded, the
calibration points, the share of covered cells in the title, in red when below
``core.calibration.coverage.LOW_COVERAGE_SHARE``.

The map draws, in the world's x–y plane (from above in a Z-up world), each camera's centre and name, its
optical axis and the horizontal edges of its field of view (rays through the left and right image-edge
midpoints), the capture box of the coverage grid, and the calibration samples' footprint (wand positions or
board corners). Files are written atomically; matplotlib is used without pyplot state (Agg).
"""

from __future__ import annotations

import io
import json
import math
import os
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from anatomocap.core.errors import InvalidCalibration
from anatomocap.io._files import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from anatomocap.core.calibration.quality import CalibrationReport

REPORT_JSON = "calibration_report.json"
CAMERA_MAP_PNG = "camera_map.png"
COVERAGE_PNG = "coverage.png"

_DPI = 100


def _strict(value):
    """JSON-safe copy: NaN and infinities become None, arrays lists."""
    if isinstance(value, dict):
        return {str(k): _strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_strict(v) for v in value]
    if isinstance(value, np.ndarray):
        return _strict(value.tolist())
    if isinstance(value, np.generic):
        return _strict(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _new_figure(**kwargs) -> Figure:
    """A pyplot-free Agg figure; matplotlib is loaded here, not when the module is (``calibration_metadata``
    is read by ``triangulate``, which must start without it)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(dpi=_DPI, layout="constrained", **kwargs)
    FigureCanvasAgg(figure)
    return figure


def report_json_text(report: CalibrationReport) -> str:
    """The report as indented strict JSON (undefined figures are ``null``)."""
    return json.dumps(_strict(report.to_dict()), indent=2, allow_nan=False) + "\n"


def _save_png(figure: Figure, path: str | os.PathLike | None) -> bytes | None:
    """Write the figure to ``path`` atomically, or return its PNG bytes when ``path`` is None."""
    if path is None:
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=_DPI)
        return buffer.getvalue()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png", dpi=_DPI)
    return None


#: The coverage figure's title where the cells hold the calibration's own points.
CALIBRATION_POINTS_TITLE = "Image cells holding calibration points (green); elsewhere the lens model extrapolates"


def plot_image_coverage(report: CalibrationReport, path: str | os.PathLike | None = None,
                        points_px: dict[str, np.ndarray] | None = None, *,
                        title: str = CALIBRATION_POINTS_TITLE) -> bytes | None:
    """Each camera's covered image cells (module docstring) as PNG, written to ``path`` or returned.

    Args:
        report: a report with ``image_coverage``.
        path: the PNG file; None returns the PNG's bytes.
        points_px: {camera: (N, 2) calibration points} to draw over the cells.
        title: what the cells hold (another title where they come from a trial's detections).

    Raises:
        InvalidCalibration: the report has no image coverage (the calibration points are unknown).
    """
    if not report.image_coverage:
        raise InvalidCalibration("the calibration's points are unknown: no image coverage to draw",
                                 field="image_coverage")
    n = len(report.image_coverage)
    columns = min(n, 4)
    rows = math.ceil(n / columns)
    figure = _new_figure(figsize=(3.6 * columns, 3.0 * rows + 0.4))
    for index, coverage in enumerate(report.image_coverage):
        axes = figure.add_subplot(rows, columns, index + 1)
        width, height = coverage.size_px
        extent = (-0.5, coverage.covered.shape[1] * coverage.cell_px - 0.5,
                  coverage.covered.shape[0] * coverage.cell_px - 0.5, -0.5)
        axes.imshow(coverage.covered, cmap="Greens", vmin=0, vmax=1.6, extent=extent, interpolation="nearest")
        points = (points_px or {}).get(coverage.camera)
        if points is not None and len(points):
            axes.scatter(points[:, 0], points[:, 1], s=0.5, c="tab:orange", alpha=0.4, linewidths=0)
        axes.set_xlim(-0.5, width - 0.5)
        axes.set_ylim(height - 0.5, -0.5)
        axes.set_aspect("equal")
        axes.set_xticks([])
        axes.set_yticks([])
        low = " — LOW" if coverage.low else ""
        axes.set_title(f"{coverage.camera}: {coverage.share:.0%} covered{low}", fontsize=9,
                       color="tab:red" if coverage.low else "black")
    figure.suptitle(title, fontsize=10)
    return _save_png(figure, path)


def plot_camera_map(report: CalibrationReport, path: str | os.PathLike | None = None, *,
                    axis_length_m: float = 1.0) -> bytes | None:
    """The cameras from above (module docstring), as PNG written to ``path`` (or returned when None)."""
    figure = _new_figure(figsize=(8.0, 7.0))
    axes = figure.add_subplot()
    samples = np.asarray(report.samples_world).reshape(-1, 3)
    if samples.size:
        axes.scatter(samples[:, 0], samples[:, 1], s=2, c="tab:orange", alpha=0.3, linewidths=0,
                     label="calibration samples")
    if report.coverage is not None:
        low, high = report.coverage.box_min_world, report.coverage.box_max_world
        axes.plot([low[0], high[0], high[0], low[0], low[0]], [low[1], low[1], high[1], high[1], low[1]],
                  color="0.6", linestyle=":", linewidth=1, label="coverage grid")
    reach = axis_length_m * 3
    for camera, quality in zip(report.rig, report.cameras, strict=True):
        centre = camera.center_world
        width, height = camera.size_px
        edges = camera.rays(np.array([[0.0, (height - 1) / 2], [width - 1.0, (height - 1) / 2]]))
        for ray in edges:
            axes.plot([centre[0], centre[0] + reach * ray[0]], [centre[1], centre[1] + reach * ray[1]],
                      color="tab:blue", linewidth=0.6, alpha=0.5)
        axis = camera.cam_from_world_rotation[2]
        axes.annotate("", xy=(centre[0] + axis_length_m * axis[0], centre[1] + axis_length_m * axis[1]),
                      xytext=(centre[0], centre[1]), arrowprops={"arrowstyle": "->", "color": "tab:blue"})
        axes.plot(centre[0], centre[1], "o", color="tab:blue")
        label = camera.name if not np.isfinite(quality.rms_px) else f"{camera.name}\n{quality.rms_px:.2f} px"
        axes.annotate(label, (centre[0], centre[1]), textcoords="offset points", xytext=(6, 6), fontsize=8)
    title = "Cameras from above (world x–y)"
    if report.held_out is not None and report.held_out.summary.count:
        title += f" — held-out 3D error mean {report.held_out.summary.mean_mm:.2f} mm"
    if report.coverage is not None and np.isfinite(report.coverage.share):
        title += f", coverage {report.coverage.share:.0%}"
    axes.set_title(title, fontsize=10)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True, linewidth=0.3)
    if samples.size or report.coverage is not None:
        axes.legend(loc="best", fontsize=8)
    return _save_png(figure, path)


def write_calibration_report(report: CalibrationReport, folder: str | os.PathLike,
                             points_px: dict[str, np.ndarray] | None = None) -> list[Path]:
    """Write ``calibration_report.json``, ``camera_map.png`` and, when the report has image coverage,
    ``coverage.png`` (with ``points_px`` drawn) into ``folder`` (created if needed).

    Returns:
        The paths written.
    """
    folder = Path(folder)
    json_path, png_path = folder / REPORT_JSON, folder / CAMERA_MAP_PNG
    text = report_json_text(report)
    with atomic_path(json_path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    plot_camera_map(report, png_path)
    written = [json_path, png_path]
    if report.image_coverage:
        plot_image_coverage(report, folder / COVERAGE_PNG, points_px)
        written.append(folder / COVERAGE_PNG)
    return written


def write_report_json(report: CalibrationReport, path: str | os.PathLike) -> None:
    """Write only the JSON document, atomically."""
    text = report_json_text(report)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def calibration_metadata(path: str | os.PathLike) -> dict:
    """The ``[metadata]`` table of a Pose2Sim/anipose calibration TOML ({} when it has none).

    Raises:
        InvalidCalibration: the file cannot be read or is not TOML.
    """
    path = Path(path)
    if path.suffix.lower() != ".toml":
        return {}
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InvalidCalibration(f"cannot read calibration file {path}: {exc}", source=str(path)) from exc
    metadata = document.get("metadata", {})
    return metadata if isinstance(metadata, dict) else {}
