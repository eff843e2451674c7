"""The real four-camera trial (pose2sim demo, 60 fps, 100 frames, cam02 VP9) end to end with MediaPipe and
strategic triangulation, against the peer's own triangulation of OpenPose BODY_25B
(``reference/pose2sim-body25b-triangulated.trc``: metres, TRC (X, Y, Z) = world (Y, Z, X))."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from anatomocap.benchmarks.detection import bone_lengths, joint_agreement_mm, reference_joints_world
from anatomocap.core.joint_centres import joint_centres_from
from anatomocap.core.reconstruction import reconstruct
from anatomocap.core.triangulation import PRESETS
from anatomocap.io.calibration import read_calibration
from anatomocap.io.openpose_json import read_openpose_folders
from anatomocap.pipeline.detect import detect_files, match_videos, parse_detector

pytestmark = [pytest.mark.realdata, pytest.mark.slow]

@pytest.fixture(scope="module")
def processed(demo_calibration, demo_videos, tmp_path_factory):
    output = tmp_path_factory.mktemp("demo") / "detections.npz"
    detections = detect_files(demo_calibration, demo_videos, parse_detector("mediapipe"), output, workers=2)
    rig = read_calibration(demo_calibration)
    markers = reconstruct(rig, detections, "strategic", PRESETS["paper"]).markers
    return detections, markers, joint_centres_from(markers)


def test_mediapipe_finds_the_person_in_every_camera(processed):
    detections, _, _ = processed
    assert detections.keypoints.shape[:2] == (4, 100)
    assert detections.camera_names == ("cam_01", "cam_02", "cam_03", "cam_04")
    assert detections.metadata["detector"] == "mediapipe-pose-full"
    assert min(detections.metadata["frames_with_people"].values()) >= 0.95
    # MediaPipe's person in cam02 disagrees with the other three views in frames 41-59 (measured: 81 % of
    # cam02's frames kept); the other cameras keep every frame.
    chosen = np.isfinite(detections.keypoints[..., 0]).any(axis=2).mean(axis=1)
    assert chosen.min() >= 0.75 and np.sort(chosen)[1] >= 0.95, chosen
    assert list(chosen) == list(detections.metadata["frames_with_subject"].values())
    assert len(detections.metadata["warnings"]) == 2  # cam01, cam02 are 1080 px wide, calibrated at 1088


def test_joint_centres_agree_with_the_peers_triangulation(demo, processed):
    _, _, centres = processed
    complete = np.isfinite(centres.points).all(axis=(1, 2))
    assert complete.mean() >= 0.95
    assert centres.metadata["joint_centres"]["source"] == "wild-keypoints"
    medians = joint_agreement_mm(centres, demo / "reference" / "pose2sim-body25b-triangulated.trc")
    print("median distance to the reference per joint (mm):", {k: round(v) for k, v in medians.items()})
    # Measured 2026-12-12: 23-94 mm per joint, 45 mm over all (hips differ most: MediaPipe's and BODY_25B's
    # hip keypoints are different definitions).
    assert medians.pop("all") < 50
    assert max(medians.values()) < 100


def test_bone_lengths_are_steady(processed):
    _, _, centres = processed
    for bone, (mean_m, cv) in bone_lengths(centres).items():
        print(f"{bone}: mean {mean_m:.3f} m, CV {cv:.1%}")
        assert 0.15 < mean_m < 0.6
        assert cv < 0.10, (bone, cv)


def test_openpose_json_of_the_peer_triangulates_to_the_peers_result(demo, demo_calibration, tmp_path):
    """The reader, the camera matching and the axes: our weighted triangulation of the peer's own 2D input
    reproduces its 3D ankles, heels and wrists to a few millimetres (where it used all cameras)."""
    with zipfile.ZipFile(demo / "reference" / "pose2sim-body25b-2d-associated-openpose-json.zip") as archive:
        archive.extractall(tmp_path)
    rig = read_calibration(demo_calibration)
    folders = match_videos(sorted(tmp_path.glob("cam*_json")), rig)
    detections = read_openpose_folders(folders, frame_rate=60.0, layout="BODY_25B")
    assert detections.keypoints.shape == (4, 100, 25, 3)
    markers = reconstruct(rig, detections, "weighted", PRESETS["paper"]).markers
    ours = markers.select(["right_ankle", "left_heel", "left_wrist"]).points
    reference = reference_joints_world(demo / "reference" / "pose2sim-body25b-triangulated.trc",
                                       ["RAnkle", "LHeel", "LWrist"])
    median_mm = np.nanmedian(np.linalg.norm(ours - reference, axis=2), axis=0) * 1000
    assert (median_mm < 5).all(), median_mm


def test_the_real_video_gives_steady_symmetric_anatomical_markers(processed):
    """The pose2sim demo through OpenCap's augmenter (height 1.72 m, mass 70 kg: Pose2Sim's demo values)."""
    from anatomocap.pipeline.augment import augment_trajectories

    _, markers, _ = processed
    result = augment_trajectories(markers, 1.72, 70.0)
    augmented = result.augmented
    block = augmented.markers.select(augmented.augmented_names).points
    coverage = np.isfinite(block).all(axis=(1, 2)).mean()
    assert coverage >= 0.95, coverage
    centres = result.joint_centres
    lengths = {}
    for bone, (a, b) in {"thigh": ("HJC", "KJC"), "shank": ("KJC", "AJC")}.items():
        for side in "RL":
            length = np.linalg.norm(centres.marker(side + a) - centres.marker(side + b), axis=1)
            lengths[side + bone] = np.nanmean(length)
            cv = np.nanstd(length) / np.nanmean(length)
            print(f"{side} {bone}: {np.nanmean(length):.3f} m, CV {cv:.1%}")
            assert 0.3 < np.nanmean(length) < 0.5 and cv < 0.05, (side, bone, cv)
    for bone in ("thigh", "shank"):
        # measured 2026-12-17: 3.1 % (thigh), 0.5 % (shank)
        assert abs(lengths["R" + bone] - lengths["L" + bone]) / lengths["R" + bone] < 0.08
    width = np.linalg.norm(augmented.markers.marker("RASIS") - augmented.markers.marker("LASIS"), axis=1)
    assert 0.18 < np.nanmedian(width) < 0.32
    # our Bell & Brand hips against the augmenter's own hip centres: measured 37 and 43 mm mean
    for name, figures in result.hip_comparison.items():
        print(name, figures)
        assert figures["frames"] >= 95 and figures["mean_mm"] < 60


def test_the_peers_openpose_keypoints_augment_too(demo, demo_calibration, tmp_path):
    """BODY_25B from OpenPose JSON (real small toes) feeds the augmenter with no derived input but the neck."""
    from anatomocap.pipeline.augment import augment_trajectories

    with zipfile.ZipFile(demo / "reference" / "pose2sim-body25b-2d-associated-openpose-json.zip") as archive:
        archive.extractall(tmp_path)
    rig = read_calibration(demo_calibration)
    detections = read_openpose_folders(match_videos(sorted(tmp_path.glob("cam*_json")), rig), frame_rate=60.0,
                                       layout="BODY_25B")
    markers = reconstruct(rig, detections, "weighted", PRESETS["paper"]).markers
    result = augment_trajectories(markers, 1.72, 70.0)
    assert set(result.augmented.details["derived_inputs"]) == {"Neck", "MidHip"}
    block = result.augmented.markers.select(result.augmented.augmented_names).points
    assert np.isfinite(block).all(axis=(1, 2)).mean() >= 0.9
