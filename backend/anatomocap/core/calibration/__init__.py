"""Camera calibration (paper §III-A; ALGORITHMS.md §6).

- ``blobs``: the wand marker's blob per short-exposure frame (static mask, single-blob rule).
- ``mocap``: mocap-assisted calibration — 2D blob centres paired with the mocap at mid-exposure, PnP from an
  intrinsic guess, robust refinement with outlier rejection and per-camera exposure offsets; mocap frame.
- ``board``: checkerboard / ChArUco corners, intrinsics, extrinsics from a board on the floor.
- ``bundle``: extrinsics from a board moved through the volume (bundle adjustment).
- ``quality``: reprojection RMS, held-out 3D wand error, coverage of the capture volume, reports.
- ``frames``: fit / held-out splits; ``synthetic``: SIMULATED inputs with a known answer.

The names below load their submodule on first use (PEP 562), so importing one submodule — the triangulation
path imports ``coverage`` — does not import SciPy's optimisers with ``bundle`` and ``quality``.
"""

from __future__ import annotations

import importlib

#: Each public name and the submodule that defines it.
_SUBMODULE = {
    "BlobConfig": "blobs",
    "BlobDetections": "blobs",
    "detect_blobs": "blobs",
    "static_mask": "blobs",
    "BoardSpec": "board",
    "BoardView": "board",
    "FloorExtrinsics": "board",
    "IntrinsicsConfig": "board",
    "IntrinsicsFit": "board",
    "calibrate_intrinsics": "board",
    "detect_board": "board",
    "floor_extrinsics": "board",
    "BoardBundle": "bundle",
    "BundleConfig": "bundle",
    "bundle_adjust_board": "bundle",
    "CameraFit": "mocap",
    "MocapCalibration": "mocap",
    "MocapCalibrationConfig": "mocap",
    "PRESETS": "mocap",
    "WandRecording": "mocap",
    "calibrate_mocap": "mocap",
    "fit_camera": "mocap",
    "recording_from_blobs": "mocap",
    "CalibrationReport": "quality",
    "Coverage": "quality",
    "WandError": "quality",
    "board_report": "quality",
    "volume_coverage": "quality",
    "wand_error": "quality",
    "wand_report": "quality",
}

__all__ = sorted(_SUBMODULE)


def __getattr__(name: str):
    """The public name ``name``, imported from its submodule on first use."""
    if name not in _SUBMODULE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_SUBMODULE[name]}"), name)
    globals()[name] = value
    return value
