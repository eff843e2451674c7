"""``anatomocap calibrate mocap|board`` and ``anatomocap calibration report`` on files (SIMULATED inputs
with a known rig), and bad input that must fail with one clear line."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from anatomocap.cli.calibrate import calibrate_app, calibration_app
from anatomocap.core.calibration.board import BoardSpec
from anatomocap.core.calibration.synthetic import (
    SmoothPath,
    render_blob_frame,
    render_board_image,
    simulate_wand,
)
from anatomocap.core.synthetic.rig import ring_rig
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.c3d import write_c3d
from anatomocap.io.calibration_inputs import write_wand_npz
from anatomocap.io.calibration_report import calibration_metadata
from anatomocap.io.calibration_toml import read_calibration_toml

# Mounted as the main command mounts them.
app = typer.Typer()
app.add_typer(calibrate_app, name="calibrate")
app.add_typer(calibration_app, name="calibration")
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def wand(tmp_path_factory):
    rig = ring_rig(4, 4.0, 2.0, (1920, 1200), 1000.0, target_world=(0.0, 0.0, 1.0),
                   distortion=(-0.2, 0.05, 0.0, 0.0, 0.0))
    rng = np.random.default_rng(2)
    recording, _ = simulate_wand(rig, rng, n_frames=600, time_offsets_s=(0.0, 5e-4, 1e-3, 0.0),
                                 path=SmoothPath(rng, (0.0, 0.0, 1.0), (1.3, 1.3, 0.6)))
    path = tmp_path_factory.mktemp("wand") / "wand.npz"
    write_wand_npz(recording, path)
    return rig, path


def test_mocap_from_centroids_then_report(wand, tmp_path):
    rig, centroids = wand
    out = tmp_path / "calib.toml"
    result = invoke("calibrate", "mocap", "--centroids", centroids, "-o", out, "--fit-fraction", "0.5",
                    "--report", tmp_path / "r.json")
    assert result.exit_code == 0, result.output
    assert "held-out 3D error (300 frames" in result.output
    calibrated = read_calibration_toml(out)
    assert calibrated.names == rig.names
    for truth, found in zip(rig, calibrated, strict=True):
        # The world is the mocap frame, in metres.
        assert np.linalg.norm(found.center_world - truth.center_world) < 0.01
    metadata = calibration_metadata(out)
    assert metadata["fit_frames"] == [[0, 299]]
    assert metadata["time_offsets_s"]["cam03"] == pytest.approx(1e-3, abs=1e-4)
    quality = json.loads((tmp_path / "r.json").read_text())
    assert quality["held_out_3d_error"]["count"] == 300

    result = invoke("calibration", "report", out, "--centroids", centroids, "-o", tmp_path / "report")
    assert result.exit_code == 0, result.output
    document = json.loads((tmp_path / "report" / "calibration_report.json").read_text())
    assert document["held_out_3d_error"]["count"] == 300
    assert document["held_out_3d_error"]["mean_mm"] == pytest.approx(quality["held_out_3d_error"]["mean_mm"])
    assert (tmp_path / "report" / "camera_map.png").stat().st_size > 10_000
    # Each camera's image coverage: in the file's metadata, in the report, drawn.
    assert set(metadata["image_coverage"]) == set(rig.names)
    assert [c["image_coverage"]["share"] for c in document["cameras"]] == \
        [metadata["image_coverage"][name]["share"] for name in rig.names]
    assert (tmp_path / "report" / "coverage.png").stat().st_size > 10_000
    assert "image coverage cam01:" in result.output


def test_mocap_options_that_conflict(wand, tmp_path):
    _, centroids = wand
    result = runner.invoke(app, ["calibrate", "mocap", "--centroids", str(centroids), "-o",
                                 str(tmp_path / "c.toml"), "--fit-fraction", "0.5", "--interleave", "50"])
    assert result.exit_code == 2 and "choose one of" in result.output
    result = runner.invoke(app, ["calibrate", "mocap", "-o", str(tmp_path / "c.toml")])
    assert result.exit_code == 2 and "--centroids or --videos" in result.output
    assert not (tmp_path / "c.toml").exists()


SMALL = ring_rig(3, 3.0, 1.5, (320, 240), 260.0, target_world=(0.0, 0.0, 1.0))
LAMP = (20.0, 30.0)


def wand_videos(folder, n_frames=150, blind=None, short=None):
    """One MJPG video per camera of SMALL: the wand's blob and a static lamp; the mocap as a C3D file."""
    rng = np.random.default_rng(5)
    path = SmoothPath(rng, (0.0, 0.0, 1.0), (0.7, 0.7, 0.4))
    recording, _ = simulate_wand(SMALL, rng, n_frames=n_frames, noise_px=0.0, path=path)
    videos = folder / "videos"
    videos.mkdir()
    for index, camera in enumerate(SMALL):
        frames = n_frames - 7 if camera.name == short else n_frames
        writer = cv2.VideoWriter(str(videos / f"{camera.name}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 50,
                                 camera.size_px, False)
        for k in range(frames):
            centre = recording.centroids_px[k, index]
            blobs = [LAMP] + ([] if camera.name == blind or not np.isfinite(centre).all() else [centre])
            writer.write(render_blob_frame(camera.size_px, blobs, sigma_px=1.5))
        writer.release()
    mocap = Trajectories(recording.mocap_points_world[:, None], ("wand",), 200.0)
    write_c3d(mocap, folder / "wand.c3d")
    return videos, folder / "wand.c3d"


def test_mocap_from_videos(tmp_path):
    videos, mocap = wand_videos(tmp_path)
    out = tmp_path / "calib.toml"
    result = invoke("calibrate", "mocap", "--videos", videos, "--mocap", mocap, "--frame-period", "0.02",
                    "--trigger-delay", "6.969e-5", "--exposure", "0.000996", "-o", out,
                    "--save-centroids", tmp_path / "blobs.npz", "--preset", "paper")
    assert result.exit_code == 0, result.output
    assert "cam01: 150 frames" in result.output
    for truth, found in zip(SMALL, read_calibration_toml(out), strict=True):
        assert abs(found.matrix[0, 0] / truth.matrix[0, 0] - 1) < 0.03
        assert np.linalg.norm(found.center_world - truth.center_world) < 0.05
    assert (tmp_path / "blobs.npz").stat().st_size > 0


def test_videos_without_blobs_or_of_different_lengths(tmp_path):
    (tmp_path / "a").mkdir()
    videos, mocap = wand_videos(tmp_path / "a", n_frames=60, blind="cam02")
    result = runner.invoke(app, ["calibrate", "mocap", "--videos", str(videos), "--mocap", str(mocap),
                                 "--frame-period", "0.02", "-o", str(tmp_path / "c.toml")])
    assert result.exit_code == 2
    assert "camera 'cam02': 0 of 60 frames have exactly one blob" in result.output
    assert "no blob in 60 frames (0-59)" in result.output
    (tmp_path / "b").mkdir()
    videos, mocap = wand_videos(tmp_path / "b", n_frames=60, short="cam03")
    result = runner.invoke(app, ["calibrate", "mocap", "--videos", str(videos), "--mocap", str(mocap),
                                 "--frame-period", "0.02", "-o", str(tmp_path / "c.toml")])
    assert result.exit_code == 2
    assert "different frame counts" in result.output and "'cam03': 53" in result.output
    assert not (tmp_path / "c.toml").exists()


BOARD = BoardSpec.checkerboard((6, 9), 0.03)
BOARD_RIG = ring_rig(2, 1.2, 1.0, (640, 480), 600.0, target_world=(0.0, 0.0, 0.0))


def board_folders(folder, blank_camera=None):
    rng = np.random.default_rng(3)
    intrinsics, floor = folder / "intrinsics", folder / "floor"
    for camera in BOARD_RIG:
        (intrinsics / camera.name).mkdir(parents=True)
        (floor / camera.name).mkdir(parents=True)
        for i in range(6):
            rotation = cv2.Rodrigues(rng.uniform(-0.5, 0.5, 3) * [1, 1, 0.4])[0]
            t = np.r_[rng.uniform(-0.1, -0.02), rng.uniform(-0.13, -0.05), rng.uniform(0.45, 0.65)]
            image = render_board_image(camera, (rotation, t), BOARD)
            if camera.name == blank_camera:
                image[:] = 90
            cv2.imwrite(str(intrinsics / camera.name / f"view{i}.png"), image)
        # The floor board at the world origin, seen from the camera's pose.
        pose = (camera.cam_from_world_rotation, camera.translation)
        cv2.imwrite(str(floor / camera.name / "floor.png"), render_board_image(camera, pose, BOARD))
    return intrinsics, floor


def test_board_intrinsics_and_floor_extrinsics(tmp_path):
    intrinsics, floor = board_folders(tmp_path)
    out = tmp_path / "board.toml"
    result = invoke("calibrate", "board", "--intrinsics", intrinsics, "--corners", "6x9", "--square-mm", "30",
                    "--extrinsics", "floor", "--extrinsics-media", floor, "-o", out, "--report",
                    tmp_path / "b.json")
    assert result.exit_code == 0, result.output
    calibrated = read_calibration_toml(out)
    for truth, found in zip(BOARD_RIG, calibrated, strict=True):
        assert abs(found.matrix[0, 0] / truth.matrix[0, 0] - 1) < 0.01
        # Floor board at the world origin: the board frame is the world, possibly turned by π about its z.
        assert abs(np.linalg.norm(found.center_world) - np.linalg.norm(truth.center_world)) < 0.02
        assert found.center_world[2] == pytest.approx(truth.center_world[2], abs=0.02)
    report = json.loads((tmp_path / "b.json").read_text())
    assert all(c["rms_px"] < 0.5 for c in report["cameras"])
    # The intrinsic fit's corners give each image's coverage, recorded in the file and read back.
    assert all(0 < c["image_coverage"]["share"] <= 1 for c in report["cameras"])
    result = invoke("calibration", "report", out, "-o", tmp_path / "report")
    assert result.exit_code == 0, result.output
    assert "the image coverage is the file's" in result.output
    assert (tmp_path / "report" / "coverage.png").is_file()


def test_board_never_found_names_the_camera_and_images(tmp_path):
    intrinsics, floor = board_folders(tmp_path, blank_camera="cam02")
    result = runner.invoke(app, ["calibrate", "board", "--intrinsics", str(intrinsics), "--corners", "6x9",
                                 "--square-mm", "30", "--extrinsics", "none", "-o", str(tmp_path / "b.toml")])
    assert result.exit_code == 2
    assert ("camera 'cam02': the board (checkerboard 6x9 inner corners, 30 mm squares) was never found"
            in result.output)
    assert "view0.png" in result.output and not (tmp_path / "b.toml").exists()


def test_board_moving_through_the_volume(tmp_path):
    from anatomocap.core.camera import Camera, Rig
    from anatomocap.core.synthetic.rig import look_at_rotation

    # Two cameras side by side, 0.6 m apart, looking at the same spot.
    cameras = []
    for name, x in (("left", -0.3), ("right", 0.3)):
        centre = np.array([x, -2.0, 1.0])
        rotation = look_at_rotation(centre, np.array([0.0, 0.0, 1.0]))
        cameras.append(Camera(name, (640, 480), BOARD_RIG.cameras[0].matrix, np.zeros(5),
                              cv2.Rodrigues(rotation)[0].reshape(3), -rotation @ centre))
    rig = Rig(tuple(cameras))
    rng = np.random.default_rng(4)
    folders = {kind: tmp_path / kind for kind in ("intrinsics", "moving")}
    for camera in rig:
        for folder in folders.values():
            (folder / camera.name).mkdir(parents=True)
        for i in range(6):
            rotation = cv2.Rodrigues(rng.uniform(-0.5, 0.5, 3) * [1, 1, 0.4])[0]
            t = np.r_[rng.uniform(-0.1, -0.02), rng.uniform(-0.13, -0.05), rng.uniform(0.45, 0.65)]
            cv2.imwrite(str(folders["intrinsics"] / camera.name / f"view{i}.png"),
                        render_board_image(camera, (rotation, t), BOARD))
    for frame in range(8):
        # The board faces the cameras (its z axis, into the board, along +y), turned a little.
        turn = cv2.Rodrigues(rng.uniform(-0.3, 0.3, 3))[0]
        world_from_board = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]) @ turn
        origin = np.r_[rng.uniform(-0.25, 0.0), rng.uniform(-0.3, 0.3), rng.uniform(0.95, 1.15)]
        for camera in rig:
            pose = (camera.cam_from_world_rotation @ world_from_board,
                    camera.cam_from_world_rotation @ origin + camera.translation)
            cv2.imwrite(str(folders["moving"] / camera.name / f"frame{frame:02d}.png"),
                        render_board_image(camera, pose, BOARD))
    out = tmp_path / "moving.toml"
    result = invoke("calibrate", "board", "--intrinsics", folders["intrinsics"], "--corners", "6x9",
                    "--square-mm", "30", "--extrinsics", "moving", "--extrinsics-media", folders["moving"],
                    "-o", out)
    assert result.exit_code == 0, result.output
    found = read_calibration_toml(out)
    baseline = np.linalg.norm(found["left"].center_world - found["right"].center_world)
    assert baseline == pytest.approx(0.6, abs=0.005)
    relative = found["left"].cam_from_world_rotation @ found["right"].cam_from_world_rotation.T
    truth = rig["left"].cam_from_world_rotation @ rig["right"].cam_from_world_rotation.T
    assert np.degrees(np.linalg.norm(cv2.Rodrigues(relative @ truth.T)[0])) < 0.2
