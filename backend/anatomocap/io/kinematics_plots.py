"""PNG plots of a kinematics summary (``anatomocap.pipeline.kinematics.run``): the joint angles over time, and the
gait curves (mean ± SD over cycles, right against left, the ground truth dashed). Matplotlib, Agg backend, no
pyplot state; every file written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from anatomocap.io._files import atomic_path

_DPI = 100
#: The angles plotted over time (when the model has them).
ANGLES = ("pelvis_tilt", "pelvis_list", "pelvis_rotation", "hip_flexion_r", "hip_flexion_l", "hip_adduction_r",
          "hip_adduction_l", "hip_rotation_r", "hip_rotation_l", "knee_angle_r", "knee_angle_l", "ankle_angle_r",
          "ankle_angle_l")
_SIDE_COLOURS = {"right": "tab:green", "left": "tab:red"}


def _save(figure: Figure, path: Path) -> None:
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png", dpi=_DPI)


def _grid(n: int) -> tuple[Figure, int]:
    columns = 3
    rows = max(1, (n + columns - 1) // columns)
    figure = Figure(figsize=(4.0 * columns, 2.6 * rows), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure, rows


def write_kinematics_plots(summary: dict, folder: str | Path) -> dict[str, Path]:
    """``angles.png`` always, ``gait_curves.png`` for a walk; returns {kind: path}."""
    folder = Path(folder)
    paths = {}
    names = [n for n in ANGLES if n in summary["angles_deg"]]
    figure, rows = _grid(len(names))
    time_s = np.asarray(summary["time_s"])
    for i, name in enumerate(names):
        axes = figure.add_subplot(rows, 3, i + 1)
        axes.plot(time_s, summary["angles_deg"][name], lw=1)
        axes.set_title(name, fontsize=9)
        axes.set_xlabel("time (s)", fontsize=8)
        axes.set_ylabel("deg", fontsize=8)
    figure.suptitle(f"Joint angles ({summary['marker_set']} markers)")
    paths["plot_angles"] = folder / "angles.png"
    _save(figure, paths["plot_angles"])
    curves = summary["gait"]["curves"]
    if curves:
        figure, rows = _grid(len(curves))
        cycle = np.arange(101)
        for i, (name, entry) in enumerate(curves.items()):
            axes = figure.add_subplot(rows, 3, i + 1)
            for side, colour in _SIDE_COLOURS.items():
                curve = entry.get(side)
                if curve:
                    mean, sd = np.asarray(curve["mean_deg"]), np.asarray(curve["sd_deg"])
                    axes.plot(cycle, mean, color=colour, lw=1.2, label=f"{side} (n={curve['cycles']})")
                    axes.fill_between(cycle, mean - sd, mean + sd, color=colour, alpha=0.2, lw=0)
                truth = entry.get("ground_truth", {}).get(side)
                if truth:
                    axes.plot(cycle, truth["mean_deg"], color=colour, lw=1, ls="--", label=f"{side} ground truth")
            axes.set_title(name, fontsize=9)
            axes.set_xlabel("% gait cycle", fontsize=8)
            axes.set_ylabel("deg", fontsize=8)
            if i == 0 and axes.get_legend_handles_labels()[0]:
                axes.legend(fontsize=7)
        figure.suptitle("Gait cycle: mean ± SD")
        paths["plot_gait_curves"] = folder / "gait_curves.png"
        _save(figure, paths["plot_gait_curves"])
    return paths
