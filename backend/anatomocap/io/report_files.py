"""Trial reports on disk: the JSON document and PNG plots (matplotlib, Agg backend, no pyplot state).

Plots follow the paper's figures: the accuracy profile with the AUC of each curve (Figs. 9, 11, 13),
per-marker box plots of errors whose whiskers reach the minimum and maximum, under the per-marker AUC
(Fig. 8), and the mean error of every camera combination against the number of cameras (Fig. 17). Every
file is written atomically.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from anatomocap.core.errors import InvalidConfig
from anatomocap.core.evaluation.errors import AccuracyProfile, ErrorReport
from anatomocap.core.evaluation.report import TrialReport
from anatomocap.core.evaluation.subsets import SubsetStudy
from anatomocap.io._files import atomic_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_DPI = 100


def report_json_text(report: TrialReport) -> str:
    """The report as indented JSON text (strict JSON: undefined values are ``null``).

    Raises:
        InvalidConfig: the report's ``method`` or ``config`` holds values JSON cannot represent.
    """
    try:
        return json.dumps(report.to_dict(), indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise InvalidConfig(f"the report cannot be written as JSON: {exc}") from exc


def write_report_json(report: TrialReport, path: str | os.PathLike) -> None:
    """Write ``report.to_dict()`` as JSON, atomically (see :func:`report_json_text`)."""
    text = report_json_text(report)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _new_figure(width_in: float, height_in: float) -> Figure:
    """A figure on its own Agg canvas (matplotlib loads here, for the commands that plot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width_in, height_in), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, path: str | os.PathLike) -> None:
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png", dpi=_DPI)


def _require(items: Mapping, what: str) -> None:
    if not items:
        raise InvalidConfig(f"nothing to plot: no {what} given")


def plot_accuracy_profiles(profiles: Mapping[str, AccuracyProfile], path: str | os.PathLike, *,
                           title: str = "Accuracy profile") -> None:
    """One curve per method (share of samples within each threshold), its AUC in the legend.

    Args:
        profiles: {method label: profile}, e.g. ``{"strategic": ..., "weighted": ...}``.
        path: the PNG file to write.
        title: figure title.

    Raises:
        InvalidConfig: ``profiles`` is empty.
    """
    _require(profiles, "accuracy profile")
    figure = _new_figure(7.0, 5.0)
    axes = figure.add_subplot()
    for label, profile in profiles.items():
        auc = "n/a" if not np.isfinite(profile.auc) else f"{profile.auc:.3f}"
        axes.plot(profile.thresholds_m * 1000.0, profile.share, label=f"{label} (AUC {auc})")
    axes.set_xlabel("error threshold (mm)")
    axes.set_ylabel("share of samples within threshold")
    axes.set_ylim(0.0, 1.0)
    axes.set_xlim(left=0.0)
    axes.grid(True, alpha=0.3)
    axes.legend(loc="lower right")
    axes.set_title(title)
    _save(figure, path)


def plot_marker_error_boxes(reports: Mapping[str, ErrorReport], path: str | os.PathLike, *,
                            title: str = "Euclidean error per marker") -> None:
    """Per-marker AUC (top) and box plots of the errors (bottom; whiskers at min and max), several methods.

    Markers are those of the first report, then any others in order of appearance; a marker without error
    samples for a method has no box for it.

    Raises:
        InvalidConfig: ``reports`` is empty.
    """
    _require(reports, "error report")
    names: list[str] = []
    for report in reports.values():
        names.extend(n for n in report.names if n not in names)
    n_methods = len(reports)
    width = 0.8 / n_methods
    figure = _new_figure(max(8.0, 0.38 * len(names) * max(1, n_methods) ** 0.5 + 2.0), 7.0)
    top, bottom = figure.subplots(2, 1, sharex=True, height_ratios=(1, 3))
    positions = np.arange(len(names), dtype=float)
    for m, (label, report) in enumerate(reports.items()):
        colour = f"C{m % 10}"
        offset = (m - (n_methods - 1) / 2) * width
        stats, at, aucs = [], [], []
        for k, name in enumerate(names):
            s = report.per_marker.get(name)
            if s is None:
                continue
            aucs.append((positions[k] + offset, s.auc))
            if s.count == 0:
                continue
            at.append(positions[k] + offset)
            stats.append({"med": s.median_m * 1000, "q1": s.q1_m * 1000, "q3": s.q3_m * 1000,
                          "whislo": s.min_m * 1000, "whishi": s.max_m * 1000, "fliers": []})
        if aucs:
            x, y = zip(*aucs, strict=True)
            top.plot(x, y, "o", color=colour, label=label, markersize=4)
        if stats:
            bottom.bxp(stats, positions=at, widths=width * 0.85, showfliers=False, patch_artist=True,
                       boxprops={"facecolor": colour, "alpha": 0.5},
                       medianprops={"color": "black"}, manage_ticks=False)
    top.set_ylabel("AUC")
    top.set_ylim(0.0, 1.0)
    top.grid(True, axis="y", alpha=0.3)
    top.legend(loc="lower right", fontsize="small")
    top.set_title(title)
    bottom.set_ylabel("error (mm)")
    bottom.set_ylim(bottom=0.0)
    bottom.grid(True, axis="y", alpha=0.3)
    bottom.set_xticks(positions, names, rotation=90)
    bottom.set_xlim(-0.6, len(names) - 0.4)
    _save(figure, path)


def plot_subset_study(study: SubsetStudy, path: str | os.PathLike, *,
                      title: str = "Mean error per camera combination") -> None:
    """Mean error of every combination against its number of cameras; best and worst per size marked."""
    figure = _new_figure(7.0, 5.0)
    axes = figure.add_subplot()
    sizes = np.array([r.n_cameras for r in study.results])
    means_mm = np.array([r.stats.mean_m for r in study.results]) * 1000.0
    shown = np.isfinite(means_mm)
    axes.plot(sizes[shown], means_mm[shown], "o", color="black", markersize=3, label="combination")
    best = [(s.n_cameras, s.best.stats.mean_m * 1000.0) for s in study.per_size]
    worst = [(s.n_cameras, s.worst.stats.mean_m * 1000.0) for s in study.per_size]
    axes.plot(*zip(*best, strict=True), "v-", color="C2", label="best per size")
    axes.plot(*zip(*worst, strict=True), "^-", color="C3", label="worst per size")
    axes.set_xlabel("number of cameras")
    axes.set_ylabel("mean error (mm)")
    axes.set_xticks(sorted(set(sizes.tolist())))
    axes.set_ylim(bottom=0.0)
    axes.grid(True, alpha=0.3)
    axes.legend()
    axes.set_title(title)
    _save(figure, path)


def write_report_plots(report: TrialReport, folder: str | os.PathLike) -> dict[str, Path]:
    """Write every plot the report has data for into ``folder``.

    Returns:
        {plot kind: path} for the files written: ``accuracy_profile`` and ``marker_errors`` (with ground
        truth), ``joint_centre_accuracy_profile`` and ``joint_centre_errors`` (with joint-centre errors),
        ``camera_subsets`` (with a subset study).
    """
    folder = Path(folder)
    label = str(report.method.get("name", "estimate"))
    written: dict[str, Path] = {}
    if report.markers is not None:
        written["accuracy_profile"] = folder / "accuracy-profile.png"
        plot_accuracy_profiles({label: report.markers.profile}, written["accuracy_profile"],
                               title="Accuracy profile: markers")
        written["marker_errors"] = folder / "marker-errors.png"
        plot_marker_error_boxes({label: report.markers}, written["marker_errors"])
    if report.joint_centres is not None:
        errors = report.joint_centres.errors
        written["joint_centre_accuracy_profile"] = folder / "joint-centre-accuracy-profile.png"
        plot_accuracy_profiles({label: errors.profile}, written["joint_centre_accuracy_profile"],
                               title="Accuracy profile: joint centres")
        written["joint_centre_errors"] = folder / "joint-centre-errors.png"
        plot_marker_error_boxes({label: errors}, written["joint_centre_errors"],
                                title="Euclidean error per joint centre")
    if report.subset_study is not None:
        written["camera_subsets"] = folder / "camera-subsets.png"
        plot_subset_study(report.subset_study, written["camera_subsets"])
    return written
