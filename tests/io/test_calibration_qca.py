import xml.etree.ElementTree as ET

import numpy as np
import pytest

from anatomocap.core.errors import InvalidCalibration
from anatomocap.io.calibration_qca import parse_calibration_qca, read_calibration_qca
from anatomocap.io.calibration_toml import read_calibration_toml

CALIBRATION = "video/pose2sim-demo/calibration"
#: The demo's TOML names serial ``cam01`` ``cam_01`` (and ``cam01.mp4`` is that camera's video).
TOML_NAMES = {f"cam0{i}": f"cam_0{i}" for i in range(1, 5)}


def test_same_cameras_as_pose2sim_toml(shared_data):
    from_qca = read_calibration_qca(shared_data / CALIBRATION / "Calib.qca.txt", camera_names=TOML_NAMES,
                                    distortion_reading="pose2sim")
    from_toml = read_calibration_toml(shared_data / CALIBRATION / "Calib_qualisys.toml")
    assert from_qca.names == from_toml.names == ("cam_01", "cam_02", "cam_03", "cam_04")
    for a, b in zip(from_qca, from_toml, strict=True):
        assert a.size_px == b.size_px == (1088, 1920)
        np.testing.assert_allclose(a.matrix, b.matrix, atol=1e-9)
        np.testing.assert_allclose(a.distortion, b.distortion, atol=1e-12)
        np.testing.assert_allclose(a.cam_from_world_rotation, b.cam_from_world_rotation, atol=1e-9)
        np.testing.assert_allclose(a.translation, b.translation, atol=1e-9)


def test_serials_are_the_default_names_and_distortion_is_read_as_written(shared_data):
    path = shared_data / CALIBRATION / "Calib.qca.txt"
    pose2sim = read_calibration_qca(path, distortion_reading="pose2sim")
    as_written = read_calibration_qca(path)
    assert pose2sim.names == ("cam01", "cam02", "cam03", "cam04")
    # cam01: radialDistortion1, 2 = -0.046183, 0.139983; tangentalDistortion1, 2 = 0.000608, 0.00069.
    np.testing.assert_allclose(as_written["cam01"].distortion, [-0.046183, 0.139983, 0.000608, 0.00069])
    np.testing.assert_allclose(pose2sim["cam01"].distortion, as_written["cam01"].distortion / 64)
    np.testing.assert_array_equal(pose2sim["cam01"].matrix, as_written["cam01"].matrix)


def test_pose_convention_by_hand(shared_data):
    """The camera sits at the file's (x, y, z) mm, looks along -row 3 of r11..r33; row 2 is up the image."""
    path = shared_data / CALIBRATION / "Calib.qca.txt"
    rig = read_calibration_qca(path)
    for element in ET.parse(path).getroot().findall("cameras/camera"):
        transform = {k: float(v) for k, v in element.find("transform").attrib.items()}
        rows = np.array([[transform[f"r{i}{j}"] for j in "123"] for i in "123"])
        centre = np.array([transform["x"], transform["y"], transform["z"]]) / 1000
        camera = rig[element.attrib["serial"]]
        np.testing.assert_allclose(camera.center_world, centre, atol=1e-12)
        ahead = centre - 2.0 * rows[2]
        np.testing.assert_allclose(camera.project(ahead[None])[0], camera.matrix[:2, 2], atol=1e-9)
        above, right = camera.project(np.stack([ahead + 0.1 * rows[1], ahead + 0.1 * rows[0]]))
        # Off the image axes only by the tangential distortion (< 0.01 px here).
        assert above[1] < camera.matrix[1, 2] - 50 and abs(above[0] - camera.matrix[0, 2]) < 0.01
        assert right[0] > camera.matrix[0, 2] + 50 and abs(right[1] - camera.matrix[1, 2]) < 0.01


def _camera(serial, model="none", left=0, top=0, right=1087, bottom=1919, viewrotation="0", skew="0.0",
            r="1 0 0 0 1 0 0 0 1", k3="0.0"):
    r_values = dict(zip([f"r{i}{j}" for i in "123" for j in "123"], r.split(), strict=True))
    rotation = " ".join(f'{k}="{v}"' for k, v in r_values.items())
    return (f'<camera active="1" model="{model}" serial="{serial}" viewrotation="{viewrotation}">'
            f'<fov_video bottom="{bottom}" left="{left}" right="{right}" top="{top}"/>'
            f'<transform {rotation} x="100" y="-2000" z="1500"/>'
            f'<intrinsic centerPointU="34816" centerPointV="61440" focalLengthU="96000" focalLengthV="96064" '
            f'radialDistortion1="-0.064" radialDistortion2="0.128" radialDistortion3="{k3}" '
            f'tangentalDistortion1="0.0064" tangentalDistortion2="-0.0032" skew="{skew}"/></camera>')


def _document(*cameras):
    body = "".join(cameras)
    return f"<?xml version='1.0' encoding='ASCII'?><calibration><cameras>{body}</cameras></calibration>"


def test_crop_offset_models_and_k3():
    rig = parse_calibration_qca(_document(_camera("a", model="Miqus Video", left=100, top=40, right=899,
                                                  bottom=639, k3="0.0128"),
                                          _camera("marker", model="Miqus M3"), _camera("b")))
    assert rig.names == ("a", "b")
    a = rig["a"]
    assert a.size_px == (800, 600)
    np.testing.assert_allclose(a.matrix, [[1500.0, 0.0, 544.0 - 100], [0.0, 1501.0, 960.0 - 40], [0, 0, 1]])
    np.testing.assert_allclose(a.distortion, [-0.064, 0.128, 0.0064, -0.0032, 0.0128])
    assert rig["b"].distortion.size == 4
    everything = parse_calibration_qca(_document(_camera("a"), _camera("marker", model="Oqus 7+")),
                                       video_only=False)
    assert everything.names == ("a", "marker")


@pytest.mark.parametrize(("camera", "message"), [
    (_camera("a", viewrotation="90"), "'a' has viewrotation=90"),
    (_camera("a", skew="12.0"), "'a' has skew=12"),
    (_camera("a", r="1 0 0 0 1 0 0 0 2"), "'a': the transform r11..r33 is not a rotation matrix"),
    (_camera("a", r="1 0 0 0 1 0 0 0 -1"), "'a': the transform r11..r33 is not a rotation matrix"),
    (_camera("a").replace('focalLengthU="96000" ', ""), "'a': <intrinsic> lacks attribute 'focalLengthU'"),
    (_camera("a").replace('x="100"', 'x="abc"'), "'a': <transform> holds a value that is not a number"),
    (_camera("a").replace('<fov_video bottom="1919" left="0" right="1087" top="0"/>', ""),
     "'a' has no <fov_video> element"),
])
def test_bad_cameras_are_named(camera, message):
    with pytest.raises(InvalidCalibration, match=message) as info:
        parse_calibration_qca(_document(camera, _camera("b")), source="lab.qca.txt")
    assert info.value.fields["camera"] == "a" and info.value.fields["source"] == "lab.qca.txt"


def test_unusable_files(tmp_path):
    with pytest.raises(InvalidCalibration, match="not a valid XML"):
        parse_calibration_qca("<calibration><cameras>")
    with pytest.raises(InvalidCalibration, match="no <cameras><camera> elements"):
        parse_calibration_qca("<calibration/>")
    with pytest.raises(InvalidCalibration, match=r"two cameras.*\(1 marker-only camera\(s\) left out"):
        parse_calibration_qca(_document(_camera("a"), _camera("m", model="Miqus M3")))
    with pytest.raises(InvalidCalibration, match="cannot read calibration file"):
        read_calibration_qca(tmp_path / "absent.qca.txt")


def test_an_unknown_distortion_reading_is_refused():
    with pytest.raises(InvalidCalibration, match="unknown distortion reading 'x64'"):
        parse_calibration_qca(_document(_camera("a"), _camera("b")), distortion_reading="x64")
