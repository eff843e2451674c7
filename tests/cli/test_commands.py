"""The ``anatomocap`` command on files: the whole chain, and bad input that must fail cleanly."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.detections import Detections
from anatomocap.core.markerset import RRIS40_LABELS
from anatomocap.io.calibration_toml import read_calibration_toml
from anatomocap.io.detections_npz import read_detections, write_detections
from anatomocap.io.trc import read_trc

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A simulated scene of the procedural subject, written by ``anatomocap simulate``."""
    folder = tmp_path_factory.mktemp("scene")
    result = invoke("simulate", "procedural", "-o", folder, "--seed", "3")
    assert result.exit_code == 0, result.output
    return folder


def test_simulate_triangulate_joint_centres_evaluate(scene, tmp_path):
    description = json.loads((scene / "scene.json").read_text())
    assert description["simulated"] is True
    out = tmp_path / "markers.trc"
    result = invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", out,
                    "--report", tmp_path / "quality.json", "--diagnostics", tmp_path / "diag.npz")
    assert result.exit_code == 0, result.output
    markers = read_trc(out)
    assert markers.names == RRIS40_LABELS and markers.frame_rate == 50.0
    assert np.isfinite(markers.points).all(axis=2).mean() > 0.99
    with np.load(tmp_path / "diag.npz") as diag:
        assert diag["ray_count"].shape == markers.points.shape[:2]
        assert ((diag["ray_count"] >= 2) | (diag["ray_count"] == 0)).all()
        # The ray count is the number of bits of the camera mask.
        bits = np.array([[bin(int(m)).count("1") for m in row] for row in diag["camera_mask"]])
        np.testing.assert_array_equal(bits, diag["ray_count"])
    quality = json.loads((tmp_path / "quality.json").read_text())
    assert quality["simulated"] is True and quality["triangulation_quality"]["overall"]["mean_ray_count"] > 2

    result = invoke("joint-centres", out, "-o", tmp_path / "jc.trc")
    assert result.exit_code == 0, result.output
    assert len(read_trc(tmp_path / "jc.trc").names) == 12

    result = invoke("evaluate", out, scene / "ground_truth.trc", "--report", tmp_path / "report.json",
                    "--plots", tmp_path / "plots")
    assert result.exit_code == 0, result.output
    assert "SIMULATED" in result.output
    report = json.loads((tmp_path / "report.json").read_text())
    overall = report["markers"]["overall"]
    assert overall["coverage"] > 0.99 and overall["mean_mm"] < 20
    assert (tmp_path / "plots" / "accuracy-profile.png").stat().st_size > 10_000


def test_y_up_and_other_formats(scene, tmp_path):
    world = tmp_path / "world.trc"
    invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", world)
    result = invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", tmp_path / "y.trc",
                    "--y-up")
    assert result.exit_code == 0
    a, b = read_trc(world).points, read_trc(tmp_path / "y.trc").points
    np.testing.assert_allclose(b, a[..., [1, 2, 0]], atol=1e-6, equal_nan=True)
    for suffix in ("c3d", "csv"):
        result = invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o",
                        tmp_path / f"m.{suffix}")
        assert result.exit_code == 0, result.output


def _fails(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    for fragment in fragments:
        assert fragment in result.output, result.output


def _write(detections: Detections, path) -> None:
    write_detections(detections, path)


def test_camera_names_must_match(scene, tmp_path):
    detections = read_detections(scene / "detections.npz")
    renamed = Detections(detections.keypoints, ("camX",) + detections.camera_names[1:], detections.keypoint_names,
                         detections.frame_rate)
    _write(renamed, tmp_path / "det.npz")
    out = tmp_path / "out.trc"
    out.write_text("previous result\n")
    _fails(invoke("triangulate", scene / "calibration.toml", tmp_path / "det.npz", "-o", out),
           "invalid-detections", "camX")
    assert out.read_text() == "previous result\n"


@pytest.mark.parametrize("case, message", [
    ("shape", "keypoints must be (cameras, frames, keypoints, 3)"),
    ("nan-confidence", "confidence(s) are NaN or outside [0, 1]"),
    ("range", "confidence(s) are NaN or outside [0, 1]"),
    ("empty", "the trial is empty"),
    ("missing-array", "missing arrays ['frame_rate']"),
    ("corrupt", "not a readable detections .npz"),
])
def test_bad_detections(scene, tmp_path, case, message):
    detections = read_detections(scene / "detections.npz")
    arrays = {"keypoints": detections.keypoints.copy(), "camera_names": np.array(detections.camera_names),
              "keypoint_names": np.array(detections.keypoint_names), "frame_rate": np.float64(50.0)}
    if case == "shape":
        arrays["keypoints"] = arrays["keypoints"][..., :2]
    elif case == "nan-confidence":
        arrays["keypoints"][0, 5, 3, 2] = np.nan
        arrays["keypoints"][0, 5, 3, :2] = 100.0
    elif case == "range":
        arrays["keypoints"][1, 0, 0] = (10.0, 10.0, 1.5)
    elif case == "empty":
        arrays["keypoints"] = arrays["keypoints"][:, :0]
    elif case == "missing-array":
        del arrays["frame_rate"]
    path = tmp_path / "det.npz"
    if case == "corrupt":
        path.write_bytes(b"PK\x03\x04 this is not an npz")
    else:
        np.savez(path, **arrays)
    out = tmp_path / "out.trc"
    _fails(invoke("triangulate", scene / "calibration.toml", path, "-o", out), "invalid-detections", message)
    assert not out.exists() and not list(tmp_path.glob(".out.trc*"))


def test_singular_camera_and_too_few_cameras(scene, tmp_path):
    text = (scene / "calibration.toml").read_text()
    rig = read_calibration_toml(scene / "calibration.toml")
    first = rig.cameras[0]
    fx = first.matrix[0, 0]
    singular = text.replace(repr(float(fx)), "0.0", 1)
    assert singular != text
    (tmp_path / "singular.toml").write_text(singular)
    _fails(invoke("triangulate", tmp_path / "singular.toml", scene / "detections.npz", "-o", tmp_path / "o.trc"),
           "invalid-calibration", first.name, "singular")
    one = text.split(f"[{rig.cameras[1].name}]")[0]
    (tmp_path / "one.toml").write_text(one)
    _fails(invoke("triangulate", tmp_path / "one.toml", scene / "detections.npz", "-o", tmp_path / "o.trc"),
           "invalid-calibration", "at least two cameras")
    assert not (tmp_path / "o.trc").exists()


def test_unknown_method_and_format(scene, tmp_path):
    _fails(invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", tmp_path / "o.trc",
                  "--method", "magic"), "invalid-config", "magic")
    _fails(invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", tmp_path / "o.xyz"),
           "unsupported marker file format")


def test_ground_truth_with_unknown_markers(scene, tmp_path):
    markers = tmp_path / "m.trc"
    invoke("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", markers)
    truth = (scene / "ground_truth.trc").read_text()
    renamed = truth
    for label in RRIS40_LABELS:
        renamed = renamed.replace(f"\t{label}\t", f"\tMYSTERY_{label}\t")
    (tmp_path / "gt.trc").write_text(renamed)
    _fails(invoke("evaluate", markers, tmp_path / "gt.trc", "--report", tmp_path / "r.json"),
           "unknown-markers", "MYSTERY_")
    assert not (tmp_path / "r.json").exists()


def test_evaluate_real_recording_with_time_offset(shared_data, tmp_path):
    """A scene from the RRIS walking trial, evaluated against the original TSV on the mocap clock."""
    walking = shared_data / "mocap" / "rris-walking.tsv"
    folder = tmp_path / "scene"
    assert invoke("simulate", walking, "-o", folder, "--seed", "1").exit_code == 0
    offset = json.loads((folder / "scene.json").read_text())["evaluate_time_offset_s"]
    invoke("triangulate", folder / "calibration.toml", folder / "detections.npz", "-o", tmp_path / "m.trc")
    on_frames = invoke("evaluate", tmp_path / "m.trc", folder / "ground_truth.trc", "--report", tmp_path / "a.json")
    on_clock = invoke("evaluate", tmp_path / "m.trc", walking, "--time-offset-s", offset, "--report",
                      tmp_path / "b.json")
    assert on_frames.exit_code == 0 and on_clock.exit_code == 0
    a = json.loads((tmp_path / "a.json").read_text())["markers"]["overall"]
    b = json.loads((tmp_path / "b.json").read_text())["markers"]["overall"]
    assert a["count"] == b["count"] and abs(a["mean_mm"] - b["mean_mm"]) < 0.01


def test_camera_subset_study(tmp_path):
    folder = tmp_path / "scene"
    assert invoke("simulate", "procedural", "-o", folder, "--cameras", "4", "--seed", "5").exit_code == 0
    result = invoke("subsets", folder / "calibration.toml", folder / "detections.npz", folder / "ground_truth.trc",
                    "--report", tmp_path / "subsets.json", "--plot", tmp_path / "subsets.png")
    assert result.exit_code == 0, result.output
    study = json.loads((tmp_path / "subsets.json").read_text())
    assert len(study["combinations"]) == 11  # C(4,2) + C(4,3) + C(4,4)
    sizes = {row["n_cameras"]: row for row in study["per_size"]}
    assert sorted(sizes) == [2, 3, 4]
    for row in sizes.values():
        assert row["best"]["mean_mm"] <= row["worst"]["mean_mm"]
    # More cameras help: the best pair is worse than the full rig.
    assert sizes[2]["best"]["mean_mm"] > sizes[4]["best"]["mean_mm"]
    assert (tmp_path / "subsets.png").stat().st_size > 10_000


def test_calibration_coverage_and_exposure_offsets_reach_the_trial(scene, tmp_path):
    """A calibration whose first camera's points covered only the left half of its image, with fitted
    exposure offsets: the trial's points seen by that camera on the right half are flagged, and the markers'
    time stamps move by the rig's mean offset."""
    from anatomocap.core.calibration.coverage import coverage_metadata, image_coverage
    from anatomocap.io.calibration_toml import write_calibration_toml

    rig = read_calibration_toml(scene / "calibration.toml")
    width, height = rig.cameras[0].size_px
    grid = np.stack(np.meshgrid(np.arange(0, width, 20.0), np.arange(0, height, 20.0)), -1).reshape(-1, 2)
    coverages = [image_coverage(c.name, c.size_px, grid[grid[:, 0] < width / 2] if i == 0 else grid)
                 for i, c in enumerate(rig)]
    offsets = {c.name: 0.001 * (i % 2) for i, c in enumerate(rig)}
    calibration = tmp_path / "calibration.toml"
    write_calibration_toml(rig, calibration, {"image_coverage": coverage_metadata(coverages),
                                              "time_offsets_s": offsets})
    out = tmp_path / "markers.trc"
    result = invoke("triangulate", calibration, scene / "detections.npz", "-o", out, "--report",
                    tmp_path / "quality.json", "--diagnostics", tmp_path / "diag.npz")
    assert result.exit_code == 0, result.output
    detections = read_detections(scene / "detections.npz")
    with np.load(tmp_path / "diag.npz") as diag:
        flags, mask = diag["uncovered"], diag["camera_mask"]
    first = detections.keypoints[detections.camera_names.index(rig.cameras[0].name)]
    expected = ((mask & 1) == 1) & (first[..., 0] >= width / 2 - 0.5)
    np.testing.assert_array_equal(flags, expected)
    assert 0.05 < flags.mean() < 0.95
    report = json.loads((tmp_path / "quality.json").read_text())["calibration_coverage"]
    markers = read_trc(out)
    triangulated = np.isfinite(markers.points).all(axis=2)
    assert report["n_uncovered"] == int((flags & triangulated).sum()) > 0
    assert report["share_uncovered"] == pytest.approx((flags & triangulated).sum() / triangulated.sum())
    assert set(report["per_marker"]) == set(RRIS40_LABELS)
    mean_offset = np.mean(list(offsets.values()))
    np.testing.assert_allclose(markers.time_s, np.arange(markers.n_frames) / markers.frame_rate + mean_offset,
                               atol=1e-5)
