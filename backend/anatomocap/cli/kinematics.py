"""``anatomocap kinematics``: OpenSim scaling and inverse kinematics of a marker file, with a gait report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def kinematics(
    markers: Annotated[Path, typer.Argument(help="the trial's 3D markers (.trc, .c3d, .csv; metres or mm per "
                                                 "the file; RRIS40, OpenCap LSTM or BODY_25B names)")],
    output: Annotated[Path, typer.Option("-o", "--output", help="folder for ik.mot, scaled.osim, summary.json, "
                                                               "gait.json, plots/")],
    height_m: Annotated[float | None, typer.Option("--height-m", help="subject height (m)")] = None,
    mass_kg: Annotated[float | None, typer.Option("--mass-kg", help="subject mass (kg)")] = None,
    static: Annotated[Path | None, typer.Option("--static", help="static trial (default: the trial's stillest "
                                                                 "standing window, else the trial itself)")] = None,
    ground_truth: Annotated[Path | None, typer.Option("--ground-truth", help="reference angles (.mot), or "
                                                      "marker-based markers (.trc/.c3d/.tsv) put through the "
                                                      "same scaling and IK: RMSE per coordinate")] = None,
    ground_truth_static: Annotated[Path | None, typer.Option("--ground-truth-static", help="static trial of the "
                                                             "marker-based ground truth")] = None,
    marker_set: Annotated[str, typer.Option("--marker-set", help="auto, rris40, lstm or body25b")] = "auto",
    y_up: Annotated[bool, typer.Option("--y-up", help="TRC inputs are in OpenSim's Y-up axes (Pose2Sim)")] = False,
) -> None:
    """Scaled model (ScaleTool + MarkerPlacer on the static pose; without one, ScaleTool on the trial's segment
    lengths, said in the summary's ``static``), joint angles (InverseKinematicsTool, .mot in
    degrees), per-coordinate range and RMSE, per-marker IK residuals, gait events and cycle curves."""
    from anatomocap.core.kinematics import Subject
    from anatomocap.pipeline.kinematics.run import kinematics_files

    subject = Subject(height_m, mass_kg)
    paths = kinematics_files(markers, output, subject, static_path=static, ground_truth=ground_truth,
                             ground_truth_static=ground_truth_static, marker_set=marker_set, y_up=y_up)
    for kind, path in paths.items():
        typer.echo(f"{kind}: {path}")
    typer.echo(summary_lines(paths["summary"]))


def summary_lines(summary_path: Path) -> str:
    """What the model was scaled from (the summary's ``static.description``, with the expected error when
    scaled from the dynamic trial), the angles' expected error and each warning about the static pose, a line
    each."""
    import json

    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    static = summary["static"]
    error = static.get("expected_error")
    extra = (f" (expected error against a static trial: {error['mean_rmse_deg']:.1f}° mean RMSE, mostly constant "
             "offsets; docs/benchmarks.md)") if error else ""
    lines = [f"scaling: {static['description']}{extra}"]
    angles = summary["expected_error"]
    if angles["measured"]:
        knees = " / ".join(f"{angles['per_coordinate'][n]['rmse_deg']:.1f}°" for n in ("knee_angle_r", "knee_angle_l")
                           if n in angles["per_coordinate"])
        lines.append(f"expected error of the angles: {angles['mean_rmse_deg']:.1f}° mean RMSE (knees {knees}), "
                     f"per coordinate in summary.json's expected_error; from {angles['source']}")
    else:
        lines.append(f"expected error of the angles: {angles['note']}")
    lines += [f"warning [{w['type']}]: {w['detail']}" for w in summary["warnings"]]
    return "\n".join(lines)
