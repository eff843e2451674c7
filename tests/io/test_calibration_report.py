"""Calibration reports on disk: strict JSON, the camera map PNG, and the TOML metadata read back."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from anatomocap.core.calibration.frames import leading_split
from anatomocap.core.calibration.mocap import calibrate_mocap
from anatomocap.core.calibration.quality import board_report, wand_report
from anatomocap.core.calibration.synthetic import SmoothPath, simulate_wand
from anatomocap.core.errors import InvalidCalibration
from anatomocap.core.synthetic.rig import ring_rig
from anatomocap.io.calibration_report import (
    calibration_metadata,
    plot_camera_map,
    plot_image_coverage,
    report_json_text,
    write_calibration_report,
)
from anatomocap.io.calibration_toml import read_calibration_toml, write_calibration_toml


def wand_case():
    rig = ring_rig(4, 4.0, 2.0, (1920, 1200), 1000.0, target_world=(0.0, 0.0, 1.0))
    rng = np.random.default_rng(1)
    recording, _ = simulate_wand(rig, rng, n_frames=600, time_offsets_s=(0.0, 3e-4, 0.0, 6e-4),
                                 path=SmoothPath(rng, (0.0, 0.0, 1.0), (1.2, 1.2, 0.6)))
    fit = leading_split(600, 0.5)
    return recording, fit, calibrate_mocap(recording, fit_frames=fit)


def test_report_files(tmp_path):
    recording, fit, calibration = wand_case()
    report = wand_report(calibration.rig, recording, fit, calibration.time_offsets_s, {"method": "test"})
    json_path, png_path, coverage_path = write_calibration_report(report, tmp_path / "report")
    document = json.loads(json_path.read_text())
    assert [c["name"] for c in document["cameras"]] == list(recording.camera_names)
    assert document["held_out_3d_error"]["count"] == report.held_out.summary.count > 250
    assert document["held_out_3d_error"]["mean_mm"] == report.held_out.summary.mean_mm
    assert 0 < document["coverage"]["share"] <= 1 and document["metadata"]["method"] == "test"
    np.testing.assert_allclose(document["cameras"][2]["centre_m"], calibration.rig.cameras[2].center_world)
    image = cv2.imread(str(png_path))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 400
    assert image.std() > 10  # not a blank canvas
    coverage = document["cameras"][0]["image_coverage"]
    assert coverage["share"] == report.image_coverage[0].share and 0 < coverage["share"] < 1
    assert len(coverage["grid"]) == 10 and {len(row) for row in coverage["grid"]} == {16}
    picture = cv2.imread(str(coverage_path))
    assert picture is not None and picture.std() > 10 and coverage_path.name == "coverage.png"


def test_a_report_without_calibration_points_has_no_coverage_picture(tmp_path):
    report = board_report(ring_rig(3), {}, {}, None)
    with pytest.raises(InvalidCalibration, match="no image coverage"):
        plot_image_coverage(report)
    assert [p.name for p in write_calibration_report(report, tmp_path)] == ["calibration_report.json",
                                                                           "camera_map.png"]


def test_undefined_figures_are_null_in_strict_json(tmp_path):
    rig = ring_rig(3)
    report = board_report(rig, {"cam01": 0.3}, {}, None)
    document = json.loads(report_json_text(report))
    assert document["cameras"][1]["rms_px"] is None and document["coverage"] is None
    plot_camera_map(report, tmp_path / "map.png")
    assert cv2.imread(str(tmp_path / "map.png")) is not None


def test_toml_metadata_round_trip(tmp_path):
    recording, fit, calibration = wand_case()
    path = tmp_path / "calib.toml"
    write_calibration_toml(calibration.rig, path, calibration.metadata("default"))
    metadata = calibration_metadata(path)
    assert metadata["method"] == "mocap-assisted" and metadata["fit_frames"] == [[0, 299]]
    assert metadata["time_offsets_s"] == calibration.time_offsets_s
    assert read_calibration_toml(path).names == recording.camera_names
    assert calibration_metadata(tmp_path / "calib.qca.txt") == {}
