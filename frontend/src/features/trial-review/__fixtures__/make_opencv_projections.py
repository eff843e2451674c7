"""Writes opencv-projections.json: world points and their pixels from OpenCV's projectPoints (pinhole with
5 and 8 distortion coefficients, fisheye), the oracle of projection.test.ts.

Run from the repository root:
    .venv/bin/python frontend/src/features/trial-review/__fixtures__/make_opencv_projections.py
"""

import json
from pathlib import Path

import cv2
import numpy as np

rng = np.random.default_rng(20261212)
cases = []
for name, fisheye, distortion in (
    ("pinhole-5", False, [-0.21, 0.08, 0.0012, -0.0008, -0.015]),
    ("pinhole-8", False, [0.05, -0.1, 0.001, 0.002, 0.01, 0.02, -0.03, 0.004]),
    ("fisheye", True, [0.02, -0.01, 0.003, -0.001]),
):
    rotation = rng.normal(size=3) * 0.6
    translation = np.array([0.2, -0.1, 4.5])
    matrix = np.array([[1500.0, 0.0, 960.0], [0.0, 1490.0, 600.0], [0.0, 0.0, 1.0]])
    points_m = rng.uniform(-1.0, 1.0, size=(25, 3))
    obj = points_m.reshape(-1, 1, 3)
    d = np.array(distortion)
    if fisheye:
        pixels = cv2.fisheye.projectPoints(obj, rotation, translation, matrix, d)[0].reshape(-1, 2)
    else:
        pixels = cv2.projectPoints(obj, rotation, translation, matrix, d)[0].reshape(-1, 2)
    cases.append({
        "camera": {"name": name, "size_px": [1920, 1200], "matrix": matrix.tolist(), "distortion": distortion,
                   "rotation": rotation.tolist(), "translation_m": translation.tolist(), "fisheye": fisheye},
        "points_mm": (points_m * 1000).tolist(),
        "pixels": pixels.tolist(),
    })
out = Path(__file__).with_name("opencv-projections.json")
out.write_text(json.dumps({"opencv": cv2.__version__, "cases": cases}, indent=1) + "\n")
print(f"wrote {out}")
