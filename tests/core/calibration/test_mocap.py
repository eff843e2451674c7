"""Mocap-assisted calibration: synthetic round trips with known cameras and exposure offsets, OpenCV as the
oracle of the plain fit, typed errors for bad input, and the held-out 3D error on the real MCalib record."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from anatomocap.core.calibration.blobs import BlobDetections
from anatomocap.core.calibration.frames import central_frames, leading_split
from anatomocap.core.calibration.mocap import (
    PRESETS,
    MocapCalibrationConfig,
    WandRecording,
    calibrate_mocap,
    correspondences,
    radial_fold,
    recording_from_blobs,
)
from anatomocap.core.calibration.quality import wand_error
from anatomocap.core.calibration.synthetic import SmoothPath, simulate_wand
from anatomocap.core.camera import Camera
from anatomocap.core.errors import CalibrationFailed
from anatomocap.core.synthetic.rig import ring_rig

OFFSETS_S = (0.0, 5e-4, 1e-3, -3e-4)


@pytest.fixture(scope="module")
def rig():
    return ring_rig(4, 3.5, 1.7, (1280, 800), 1000.0, target_world=(0.0, 0.0, 1.0),
                    distortion=(-0.25, 0.08, 0.001, -0.0005, 0.0))


def scene(rig, seed, offsets=OFFSETS_S, n_frames=750):
    rng = np.random.default_rng(seed)
    return simulate_wand(rig, rng, n_frames=n_frames, time_offsets_s=offsets, noise_px=0.1,
                         path=SmoothPath(rng, (0.0, 0.0, 1.0), (1.4, 1.4, 0.7)))[0]


def rotation_deg(a, b):
    relative = a.cam_from_world_rotation @ b.cam_from_world_rotation.T
    return float(np.degrees(np.linalg.norm(cv2.Rodrigues(relative)[0])))


def test_round_trip_recovers_cameras_and_exposure_offsets(rig):
    # The default's fit with the truth's lens model (its choice among models is tested on real data below).
    config = replace(PRESETS["default"], distortion="k1k2p1p2", lens_candidates=())
    calibration = calibrate_mocap(scene(rig, 3), config)
    for truth, fit in zip(rig, calibration.fits, strict=True):
        found = fit.camera
        assert abs(found.matrix[0, 0] / truth.matrix[0, 0] - 1) < 0.002  # focal within 0.2 %
        assert np.abs(found.matrix[:2, 2] - truth.matrix[:2, 2]).max() < 3.0  # principal point within 3 px
        assert rotation_deg(found, truth) < 0.2
        assert np.linalg.norm(found.center_world - truth.center_world) < 0.005  # centre within 5 mm
        np.testing.assert_allclose(found.project(np.array([[0.3, -0.2, 1.2]])),
                                   truth.project(np.array([[0.3, -0.2, 1.2]])), atol=0.5)
        # 0.1 px noise per coordinate: the RMS of the 2D error is 0.1·√2.
        assert 0.12 < fit.rms_px < 0.16
    np.testing.assert_allclose(list(calibration.time_offsets_s.values()), OFFSETS_S, atol=5e-5)
    assert calibration.mean_time_offset_s == pytest.approx(np.mean(list(calibration.time_offsets_s.values())))


def test_ignoring_the_exposure_offsets_costs_accuracy(rig):
    recording = scene(rig, 4)
    fit = leading_split(recording.n_frames, 0.5)
    times = recording.frame_times_s
    errors = {}
    for name in ("plain", "default"):
        calibration = calibrate_mocap(recording, PRESETS[name], fit)
        offset = calibration.mean_time_offset_s
        reference = recording.mocap_at(times + offset)
        errors[name] = wand_error(calibration.rig, recording.centroids_px, reference, ~fit)
        errors[name + " rms"] = max(f.rms_px for f in calibration.fits)
    assert errors["default rms"] < 0.16 < errors["plain rms"]
    assert errors["default"].summary.mean_mm < errors["plain"].summary.mean_mm


def test_plain_fit_matches_opencv_calibrate_camera(rig):
    recording = scene(rig, 5, offsets=None)
    calibration = calibrate_mocap(recording, PRESETS["plain"])
    for index, fit in enumerate(calibration.fits):
        name = recording.camera_names[index]
        _, points, pixels = correspondences(recording, name, np.arange(recording.n_frames))
        guess = rig[name].matrix.copy()
        rms, matrix, distortion, rvecs, tvecs = cv2.calibrateCamera(
            [points.astype(np.float32)], [pixels.astype(np.float32)], rig[name].size_px, guess, None,
            flags=cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3)
        np.testing.assert_allclose(fit.camera.matrix, matrix, rtol=2e-4, atol=0.05)
        np.testing.assert_allclose(fit.camera.distortion, distortion.reshape(-1)[:4], atol=2e-4)
        np.testing.assert_allclose(fit.camera.translation, tvecs[0].reshape(3), atol=2e-4)
        assert fit.rms_px == pytest.approx(rms, rel=1e-3)


def test_a_camera_that_never_saw_the_wand_is_named(rig):
    recording = scene(rig, 6, n_frames=200)
    centroids = recording.centroids_px.copy()
    centroids[:, 2] = np.nan
    blind = WandRecording(recording.camera_names, recording.image_sizes_px, centroids,
                          recording.mocap_points_world, recording.mocap_time_s, recording.frame_period_s)
    with pytest.raises(CalibrationFailed, match="cam03.*never saw the wand") as info:
        calibrate_mocap(blind)
    assert info.value.fields["cameras"] == ["cam03"]
    fit = np.zeros(200, bool)
    fit[:150] = True
    centroids[:150, 2] = np.nan
    centroids[150:, 2] = recording.centroids_px[150:, 2]
    late = WandRecording(recording.camera_names, recording.image_sizes_px, centroids,
                         recording.mocap_points_world, recording.mocap_time_s, recording.frame_period_s)
    with pytest.raises(CalibrationFailed, match="cam03.*fit frames \\(0-149\\)"):
        calibrate_mocap(late, fit_frames=fit)


def test_too_few_correspondences_name_the_camera_and_frames(rig):
    recording = scene(rig, 7, n_frames=200)
    fit = np.zeros(200, bool)
    fit[10:40] = True
    message = "cam01.*30 2D-3D correspondences \\(frames 10-39\\).*50"
    with pytest.raises(CalibrationFailed, match=message) as info:
        calibrate_mocap(recording, fit_frames=fit)
    assert info.value.fields["frames"] == [[10, 39]] and info.value.fields["needed"] == 50


def test_centres_that_do_not_match_the_mocap_are_refused(rig):
    recording = scene(rig, 8, n_frames=200)
    rng = np.random.default_rng(0)
    centroids = recording.centroids_px.copy()
    centroids[:, 1] = rng.uniform([0, 0], [1280, 800], (200, 2))  # another camera's video, say
    wrong = WandRecording(recording.camera_names, recording.image_sizes_px, centroids,
                          recording.mocap_points_world, recording.mocap_time_s, recording.frame_period_s)
    with pytest.raises(CalibrationFailed, match="cam02") as info:
        calibrate_mocap(wrong)
    assert info.value.fields["camera"] == "cam02"


def blobs(camera, n_frames, found):
    reasons = np.array(["ok" if f else "no-blob" for f in found])
    return BlobDetections(camera=camera, centroids_px=np.where(np.array(found)[:, None], 10.0, np.nan),
                          reasons=reasons, n_blobs=np.array(found, int), areas_px=np.array(found, int) * 9,
                          static_mask=np.zeros((8, 8), bool))


def test_videos_with_mismatched_lengths_or_without_blobs_are_refused():
    mocap = np.zeros((100, 3))
    times = np.arange(100) / 200
    with pytest.raises(CalibrationFailed, match="different frame counts.*'a': 60.*'b': 59") as info:
        recording_from_blobs([blobs("a", 60, [True] * 60), blobs("b", 59, [True] * 59)], [(8, 8)] * 2, mocap,
                             times, 0.02)
    assert info.value.fields["frame_counts"] == {"a": 60, "b": 59}
    found = [True] * 10 + [False] * 50
    message = "camera 'b': 10 of 60 frames.*no blob in 50 frames \\(10-59\\)"
    with pytest.raises(CalibrationFailed, match=message):
        recording_from_blobs([blobs("a", 60, [True] * 60), blobs("b", 60, found)], [(8, 8)] * 2, mocap, times,
                             0.02)


@pytest.mark.realdata
def test_held_out_error_on_the_mcalib_record(shared_data):
    from anatomocap.io.calibration_inputs import read_wand_npz

    recording = read_wand_npz(shared_data / "calibration/mcalib-benchmark-first60s/wand.npz")
    n = recording.n_frames
    fit = np.zeros(n, bool)
    fit[0:n // 2:3] = True  # every third frame of the first 30 s (a subsample keeps the test fast)
    held_out = np.arange(n) >= n // 2  # the last 30 s, never used in the fit
    calibration = calibrate_mocap(recording, PRESETS["default"], fit)
    times = recording.frame_times_s
    nominal = wand_error(calibration.rig, recording.centroids_px, recording.mocap_at(times), held_out)
    offset = calibration.mean_time_offset_s
    fitted = wand_error(calibration.rig, recording.centroids_px, recording.mocap_at(times + offset), held_out)
    assert nominal.summary.count == 1500
    assert nominal.summary.mean_mm <= 2.0  # the target (authors: 1.36 mm on separate records)
    # The cameras expose later than the nominal model: against the mocap at the fitted time the error drops.
    assert 0.0 < offset < 0.002
    assert fitted.summary.mean_mm < 0.8 * nominal.summary.mean_mm
    assert max(f.rms_px for f in calibration.fits) < 0.3


def test_a_folding_radial_model_is_recognised(rig):
    camera = rig.cameras[0]
    assert not radial_fold(camera)  # the test rig's k1 -0.25, k2 0.08 grow monotonically over its image
    folded = Camera(name="wide", size_px=camera.size_px, matrix=camera.matrix, distortion=(-0.6, 0.0, 0, 0),
                    rotation=camera.rotation, translation=camera.translation)
    assert radial_fold(folded)  # r(1 - 0.6 r²) turns back at r = 0.75, inside 1.2 × the corner's r ≈ 0.76
    # As strong a barrel (18 % at the corner) from the rational model's denominator does not fold.
    bounded = Camera(name="rational", size_px=camera.size_px, matrix=camera.matrix,
                     distortion=(0.1, 0, 0, 0, 0, 0.4, 0, 0), rotation=camera.rotation,
                     translation=camera.translation)
    assert not radial_fold(bounded)


@pytest.mark.realdata
def test_the_default_extrapolates_beyond_the_fitted_image_region(shared_data):
    """The issue's spatial hold-out on a subset (3 cameras, every other frame): fitted on the central part of
    the images, the default stays close outside it, where the polynomial lens model of the former default
    goes astray."""
    from anatomocap.io.calibration_inputs import read_wand_npz

    full = read_wand_npz(shared_data / "calibration/mcalib-benchmark-first60s/wand.npz")
    recording = replace(full, camera_names=full.camera_names[:3], image_sizes_px=full.image_sizes_px[:3],
                        centroids_px=full.centroids_px[:, :3])
    seen2 = recording.seen().sum(axis=1) >= 2
    central = central_frames(recording.centroids_px, recording.image_sizes_px, 0.6) & seen2
    every_other = np.arange(recording.n_frames) % 2 == 0
    fit, inside, outside = central & every_other, central & ~every_other, ~central & seen2
    errors = {}
    for name, config in (("default", PRESETS["default"]), ("former", MocapCalibrationConfig())):
        calibration = calibrate_mocap(recording, config, fit)
        reference = recording.mocap_at(recording.frame_times_s + calibration.mean_time_offset_s)
        errors[name] = [wand_error(calibration.rig, recording.centroids_px, reference, frames).summary.mean_mm
                        for frames in (inside, outside)]
        if name == "default":
            assert all(set(f.holdout_px) == set(config.lens_candidates) for f in calibration.fits)
    (inside_mm, outside_mm), (_, former_outside_mm) = errors["default"], errors["former"]
    print(f"inside {inside_mm:.2f} mm, outside {outside_mm:.2f} mm; former default outside "
          f"{former_outside_mm:.2f} mm")
    assert inside_mm <= 1.3  # the goals: inside <= 1.3 mm, outside <= 1.5 × inside
    assert outside_mm <= 1.5 * inside_mm and outside_mm < 0.5 * former_outside_mm
