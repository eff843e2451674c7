"""``anatomocap detect`` and ``anatomocap process`` on the real four-camera trial, as a process runs them
(the console script), and their clean failures."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from anatomocap.io.detections_npz import read_detections
from anatomocap.io.trc import read_trc

pytestmark = [pytest.mark.realdata, pytest.mark.slow]


def anatomocap(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "anatomocap.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=600)


#: Knee flexion in adult gait, degrees: ≈ 0–5° at heel strike, ≈ 15–20° in loading response, ≈ 5° at mid-stance,
#: ≈ 60–65° peak in swing
#: (Perry & Burnfield, Gait Analysis, 2nd ed., 2010, ch. 4; Winter, Biomechanics and Motor Control of Human
#: Movement, 4th ed., 2009): the sanity bounds are that range widened by the augmented path's known knee offset
#: (up to +23°, issue #29, docs/benchmarks.md) and a dynamic-trial scaling's (≈ +2–4°).
KNEE_PLAUSIBLE_DEG = (-10.0, 95.0)


def test_process_a_trial_folder(shared_data, tmp_path):
    """MediaPipe → triangulate → augment (with height and mass) → joint centres → kinematics → report; one
    detection run. The demo has no static trial and no still window (#30): the model is scaled from the trial."""
    demo = shared_data / "video" / "pose2sim-demo"
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    refused = anatomocap("process", demo, "-o", tmp_path / "no", "--calibration", calibration, "--augment", "yes",
                         "--height-m", "1.72")
    assert refused.returncode == 2 and "error [invalid-subject]: The anatomical markers need the subject's mass (kg)" \
        in refused.stderr
    assert not (tmp_path / "no").exists()  # refused before anything was detected or written
    result = anatomocap("process", demo, "-o", tmp_path / "out", "--calibration", calibration, "--workers", "2",
                        "--height-m", "1.72", "--mass-kg", "70", "--kinematics")
    assert result.returncode == 0, result.stderr
    assert "scaling: scaled from the dynamic trial" in result.stdout and "expected error" in result.stdout
    kinematics = json.loads((tmp_path / "out" / "kinematics" / "summary.json").read_text())
    assert kinematics["static"]["source"] == "dynamic-trial" and kinematics["marker_set"] == "lstm"
    assert kinematics["frames"] == 100 and kinematics["static"]["frames_used"] >= 80
    for side in ("r", "l"):
        knee = np.array(kinematics["angles_deg"][f"knee_angle_{side}"])
        assert KNEE_PLAUSIBLE_DEG[0] < knee.min() and knee.max() < KNEE_PLAUSIBLE_DEG[1], (side, knee.min(),
                                                                                             knee.max())
        assert np.ptp(knee) > 20.0                          # the person walks: the knee bends
    assert kinematics["ik_residuals_mm"]["mean"] < 40.0
    assert "43 markers augmented by opencap-lstm-v0.3 in 100.0% of frames" in result.stdout
    assert "all present in 100.0% of frames" in result.stdout
    detections = read_detections(tmp_path / "out" / "detections.npz")
    assert detections.keypoints.shape == (4, 100, 25, 3) and detections.metadata["simulated"] is False
    markers = read_trc(tmp_path / "out" / "markers-augmented.trc")
    sources = markers.metadata["marker_sources"]["sources"]
    assert sources["RASIS"] == "augmented" and sources["left_hip"] == "detected"
    centres = read_trc(tmp_path / "out" / "joint-centres.trc")
    assert centres.points.shape == (100, 12, 3) and np.isfinite(centres.points).all()
    raw_hips = read_trc(tmp_path / "out" / "markers.trc").select(["right_hip", "left_hip"]).points
    # the hips come from the augmented ASIS/PSIS (Bell & Brand), not from MediaPipe's hip keypoints
    assert np.median(np.linalg.norm(centres.select(["RHJC", "LHJC"]).points - raw_hips, axis=2)) > 0.01
    quality = json.loads((tmp_path / "out" / "quality.json").read_text())
    assert quality["method"]["detector"] == "mediapipe-pose-full"
    assert not (tmp_path / "out" / "detections.npz.parts").exists()


def test_detect_refuses_a_folder_with_two_calibrations(shared_data, tmp_path):
    result = anatomocap("process", shared_data / "video" / "pose2sim-demo", "-o", tmp_path / "out")
    assert result.returncode == 2
    assert "2 calibration files" in result.stderr and "--calibration" in result.stderr


def test_detect_names_the_unknown_camera(shared_data, tmp_path):
    demo = shared_data / "video" / "pose2sim-demo"
    stray = tmp_path / "side_view.mp4"
    shutil.copy(demo / "videos" / "cam01.mp4", stray)
    result = anatomocap("detect", demo / "videos" / "cam02.mp4", stray, "--calibration",
                        demo / "calibration" / "Calib_qualisys.toml", "-o", tmp_path / "d.npz")
    assert result.returncode == 2
    assert "error [invalid-video]: side_view.mp4: no camera of the calibration" in result.stderr
    assert not (tmp_path / "d.npz").exists()


def test_detect_reads_openpose_json_folders(shared_data, tmp_path):
    import zipfile

    demo = shared_data / "video" / "pose2sim-demo"
    with zipfile.ZipFile(demo / "reference" / "pose2sim-body25b-2d-associated-openpose-json.zip") as archive:
        archive.extractall(tmp_path)
    folders = sorted(tmp_path.glob("cam0*_json"))
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    refused = anatomocap("detect", *folders, "--calibration", calibration, "-o", tmp_path / "d.npz")
    assert refused.returncode == 2 and "give --frame-rate" in refused.stderr
    result = anatomocap("detect", *folders, "--calibration", calibration, "-o", tmp_path / "d.npz",
                        "--frame-rate", "60")
    assert result.returncode == 0, result.stderr
    detections = read_detections(tmp_path / "d.npz")
    assert detections.camera_names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert detections.keypoints.shape == (4, 100, 25, 3) and detections.frame_rate == 60
    assert detections.metadata["detector"] == "openpose-json:BODY_25B"


def test_detect_simulates_a_recording_in_the_calibrations_cameras(shared_data, tmp_path):
    calibration = shared_data / "video" / "pose2sim-demo" / "calibration" / "Calib_qualisys.toml"
    result = anatomocap("detect", "--calibration", calibration, "--detector",
                        f"simulated:{shared_data / 'mocap' / 'rris-walking.tsv'}", "-o", tmp_path / "d.npz")
    assert result.returncode == 0, result.stderr
    assert "SIMULATED" in result.stdout
    detections = read_detections(tmp_path / "d.npz")
    assert detections.metadata["simulated"] is True and detections.frame_rate == 50
    assert detections.camera_names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert np.isfinite(detections.keypoints[..., 0]).any()
