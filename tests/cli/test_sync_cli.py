"""``anatomocap sync`` and ``triangulate --sync`` on files: a SIMULATED scene of real walking (RRIS,
../shared/data) whose cameras started at known offsets."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.synthetic.corruption import CorruptionModel
from anatomocap.core.synthetic.rig import fit_ring_rig
from anatomocap.core.synthetic.unsynchronised import simulate_unsynchronised_scene
from anatomocap.core.vertical import to_z_up
from anatomocap.io.calibration_toml import write_calibration_toml
from anatomocap.io.detections_npz import write_detections
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.trc import read_trc

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def files(shared_data, tmp_path_factory):
    walking = to_z_up(read_ground_truth(shared_data / "mocap" / "rris-walking.tsv"))[0]
    rig = fit_ring_rig(walking.points, n_cameras=4)
    delays = dict(zip(rig.names, (0.06, 0.086, 0.008, 0.068), strict=True))
    scene = simulate_unsynchronised_scene(walking, rig, CorruptionModel.preset("default"), 0, delays_s=delays)
    folder = tmp_path_factory.mktemp("unsynchronised")
    write_calibration_toml(rig, folder / "calibration.toml")
    write_detections(scene.detections, folder / "detections.npz")
    return folder, scene


def test_sync_then_triangulate(files, tmp_path):
    folder, scene = files
    result = invoke("sync", folder / "detections.npz", "--calibration", folder / "calibration.toml",
                    "-o", tmp_path / "sync.json")
    assert result.exit_code == 0, result.output
    document = json.loads((tmp_path / "sync.json").read_text())
    assert set(document) == {"reference", "offsets_s", "confidence", "frame_rates", "method"}
    assert document["reference"] == "cam01"
    for camera, offset in scene.offsets_s.items():
        assert abs(document["offsets_s"][camera] - offset) <= 2.5e-3, (camera, document["offsets_s"])
    assert "cam03" in result.output and "confidence" in result.output

    refused = invoke("triangulate", folder / "calibration.toml", folder / "detections.npz", "-o", tmp_path / "m.trc")
    assert refused.exit_code == 2 and "synchronise them first" in refused.output, refused.output

    result = invoke("triangulate", folder / "calibration.toml", folder / "detections.npz", "-o", tmp_path / "m.trc",
                    "--sync", tmp_path / "sync.json")
    assert result.exit_code == 0, result.output
    assert "span kept: reference frames 2–" in result.output, result.output  # cam02 starts 1.3 frames late
    markers = read_trc(tmp_path / "m.trc")
    assert markers.time_s[0] == pytest.approx(2 / 50.0, abs=1e-4)


def test_bad_sync_file_names_the_problem(files, tmp_path):
    folder, _ = files
    (tmp_path / "bad.json").write_text(json.dumps({"reference": "cam01", "offsets_s": {"cam01": 0.0},
                                                   "frame_rates": {"cam01": 50.0}}))
    result = invoke("triangulate", folder / "calibration.toml", folder / "detections.npz", "-o", tmp_path / "m.trc",
                    "--sync", tmp_path / "bad.json")
    assert result.exit_code == 2 and "synchronisation-failed" in result.output and "'cam02'" in result.output
    assert not (tmp_path / "m.trc").exists()


def test_process_refuses_an_unknown_sync_before_detecting(shared_data, tmp_path):
    result = invoke("process", shared_data / "video" / "pose2sim-demo", "-o", tmp_path / "out",
                    "--calibration", shared_data / "video" / "pose2sim-demo" / "calibration" / "Calib_qualisys.toml",
                    "--sync", tmp_path / "missing.json")
    assert result.exit_code == 2 and "neither 'auto' nor a SYNC.json file" in result.output, result.output
    assert not (tmp_path / "out").exists()
