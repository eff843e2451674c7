"""``anatomocap augment``: triangulated wild keypoints → anatomical markers (OpenCap's LSTM augmenter v0.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from anatomocap.core.extras import require_torch


def augment(
    keypoints: Annotated[Path, typer.Argument(help="triangulated wild keypoints: .trc, .c3d or .csv")],
    output: Annotated[Path, typer.Option("-o", "--output", help="markers file: .trc, .c3d or .csv")],
    height_m: Annotated[float, typer.Option("--height-m", help="the subject's height, metres")],
    mass_kg: Annotated[float, typer.Option("--mass-kg", help="the subject's mass, kilograms")],
    joint_centres: Annotated[Path | None, typer.Option("--joint-centres", help="also write the 12 joint "
                                                       "centres from the augmented markers")] = None,
    y_up: Annotated[bool, typer.Option("--y-up", help="the TRC input is in OpenSim's Y-up axes; so are the "
                                                      "outputs")] = False,
    model: Annotated[Path | None, typer.Option("--model", help="a lab augmenter checkpoint (anatomocap "
                                               "augmenter train); default: OpenCap's LSTM v0.3")] = None,
) -> None:
    """Anatomical markers (ASIS, PSIS, epicondyles, malleoli, C7, …) from wild keypoints with OpenCap's LSTM
    augmenter v0.3 or a lab's own (``--model``); every output says which markers were detected and which
    augmented, by which model."""
    import numpy as np

    from anatomocap.pipeline.augment import augment_files

    augmenter = None
    if model is not None:
        require_torch("the lab's own augmenter")
        from anatomocap.io.augmenter_checkpoint import load_lab_augmenter

        augmenter = load_lab_augmenter(model)
    result = augment_files(keypoints, output, height_m=height_m, mass_kg=mass_kg,
                           joint_centres_path=joint_centres, y_up=y_up, augmenter=augmenter)
    augmented = result.augmented
    block = augmented.markers.select(augmented.augmented_names).points
    coverage = np.isfinite(block).all(axis=(1, 2)).mean()
    typer.echo(f"{output}: {len(augmented.detected_names)} detected + {len(augmented.augmented_names)} augmented "
               f"markers ({augmented.model}, sha256 {augmented.sha256[:12]}…), {augmented.markers.n_frames} "
               f"frames, all augmented markers present in {coverage:.1%}")
    for name, figures in result.hip_comparison.items():
        if figures["frames"]:
            typer.echo(f"{name}: Bell & Brand vs the augmenter's own hip centre: {figures['mean_mm']:.1f} mm mean, "
                       f"{figures['p95_mm']:.1f} mm p95")
