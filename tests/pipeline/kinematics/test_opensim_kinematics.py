"""Scaling and IK with OpenSim on the real RRIS recordings (short windows: IK takes a few ms per frame), the
RRIS40 marker set's consistency, and the command's clean failures (nothing written)."""

from __future__ import annotations

import json
import re
from importlib.resources import files

import numpy as np
import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.kinematics import KinematicsConfig, Subject
from anatomocap.core.markerset import RRIS40
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.io.opensim_storage import read_mot
from anatomocap.io.trc import read_trc, write_trc
from anatomocap.pipeline.kinematics.run import run_kinematics, write_kinematics

runner = CliRunner()
#: MARKERSET.md's segment of each RRIS40 landmark → the model bodies it may sit on.
SEGMENT_BODIES = {"head": {"head"}, "trunk": {"torso"}, "pelvis": {"pelvis"}, "right scapula": {"torso"}}


def test_the_rris40_marker_file_places_every_landmark_on_its_segment():
    text = (files("anatomocap.pipeline.kinematics") / "data" / "Markers_RRIS40.xml").read_text()
    placed = dict(re.findall(r'<Marker name="(\w+)">.*?/bodyset/(\w+)<', text, re.S))
    assert sorted(placed) == sorted(m.label for m in RRIS40)
    for landmark in RRIS40:
        body = placed[landmark.label]
        if landmark.segment in SEGMENT_BODIES:
            assert body in SEGMENT_BODIES[landmark.segment], landmark
        else:
            assert body.endswith("_" + landmark.label[0].lower()) or body == "torso", landmark


def _short(trajectories: Trajectories, n: int) -> Trajectories:
    return Trajectories(trajectories.points[:n], trajectories.names, trajectories.frame_rate,
                        trajectories.time_s[:n], dict(trajectories.metadata))


@pytest.fixture(scope="module")
def rris(shared_data):
    walking = read_ground_truth(shared_data / "mocap" / "rris-walking.tsv")
    static = read_ground_truth(shared_data / "mocap" / "rris-static.tsv")
    return _short(walking, 120), static


def test_scaling_and_ik_of_real_mocap_fit_the_markers(rris, tmp_path):
    walking, static = rris
    result = run_kinematics(walking, Subject(1.70, 65.0), static=static, work=tmp_path)
    summary = result.summary
    assert summary["marker_set"] == "rris40" and summary["static"]["source"] == "static-trial"
    assert summary["frames"] == walking.n_frames
    residuals = summary["ik_residuals_mm"]["per_marker"]
    lower = ["RFAL", "RTAM", "LFAL", "LTAM", "RFCC", "LFCC", "RFMT5", "LFMT5"]
    assert max(residuals[m]["mean"] for m in lower) < 20.0, residuals
    knee = summary["coordinates"]["knee_angle_r"]["range_deg"]
    assert 0.0 <= knee[0] < knee[1] < 100.0 and knee[1] - knee[0] > 10.0   # a walk bends the knee
    angles = read_mot(result.ik.motion)
    assert np.isfinite(angles.values).all() and len(angles.time_s) == walking.n_frames
    # every angle has its expected error beside it, named by benchmark and recording; the upright static that
    # stands still gives one warning only: it lasts 0.39 s, less than OpenCap's 1 s
    error = summary["expected_error"]
    assert error["measured"] and set(error["per_coordinate"]) >= {"knee_angle_r", "hip_flexion_l"}
    assert 0 < error["per_coordinate"]["knee_angle_r"]["rmse_deg"] < 5.0
    assert error["per_coordinate"]["knee_angle_r"]["recording"] in error["source"] and "SIMULATED" in error["source"]
    assert [(w["type"], w["duration_s"]) for w in summary["warnings"]] == [("static-too-short", 0.39)]
    assert summary["static"]["motion"]["p95_mm"] < 60.0
    # the same trial as its own reference has zero RMSE
    (tmp_path / "again").mkdir()
    again = run_kinematics(walking, Subject(1.70, 65.0), static=static, reference=angles, work=tmp_path / "again")
    assert again.summary["mean_rmse_deg"] == pytest.approx(0.0, abs=1e-3)


def test_a_walk_without_a_static_trial_is_scaled_from_itself(rris, tmp_path):
    """Regression (#30): no static trial and no still window gave 'no static pose … move at 0.677 m/s'."""
    walking, static = rris
    result = run_kinematics(walking, Subject(1.70, 65.0), work=tmp_path)
    pose = result.summary["static"]
    assert pose["source"] == "dynamic-trial" and pose["description"].startswith("scaled from the dynamic trial")
    assert pose["frames_used"] >= 0.85 * walking.n_frames
    femur = pose["segments"]["femur_r"]
    assert 0.8 < femur["scale"] < 0.9 and femur["pairs"]["RASIS–RFLE"]["frames"] == pose["frames_used"]
    assert pose["expected_error"]["per_coordinate"]["knee_angle_r"]["rmse_deg"] > 0
    assert "SIMULATED" in pose["expected_error"]["source"]
    (tmp_path / "static").mkdir()
    by_static = run_kinematics(walking, Subject(1.70, 65.0), static=static, work=tmp_path / "static")
    # the same segment lengths as the static trial within a few per cent: the scaled tibia is as long
    tibia = pose["segments"]["tibia_r"]["pairs"]["RFLE–RFAL"]["length_m"]
    static_tibia = np.linalg.norm(np.nanmean(static.marker("RFLE") - static.marker("RFAL"), axis=0))
    assert tibia == pytest.approx(static_tibia, rel=0.03)
    knee = result.summary["coordinates"]["knee_angle_r"]["range_deg"]
    assert knee[1] - knee[0] > 40.0                                   # a walk bends the knee
    # the curve's shape is the static-scaled one's up to an offset (docs/benchmarks.md: SD 5° at the knee)
    difference = result.ik.angles.column("knee_angle_r") - by_static.ik.angles.column("knee_angle_r")
    assert np.std(difference) < 7.0
    assert max(result.summary["ik_residuals_mm"]["per_marker"][m]["mean"] for m in ("RFAL", "LFAL")) < 30.0


def test_a_moving_static_that_solves_away_from_neutral_is_warned_about(rris, tmp_path):
    """A 'static trial' that is really the first 0.125 s of the walk, solved without the neutral hold: the
    warnings name the moving marker, the joints off neutral and the static's length (0.12 s)."""
    walking, _ = rris
    result = run_kinematics(_short(walking, 12), Subject(1.70, 65.0), static=_short(walking, 25),
                            config=KinematicsConfig(static_neutral=()), work=tmp_path)
    warnings = {w["type"]: w for w in result.summary["warnings"][::-1] if w.get("source") != "measured"}
    assert set(warnings) == {"static-too-short", "static-not-still", "bent-static"}, result.summary["warnings"]
    assert warnings["static-too-short"]["duration_s"] == pytest.approx(0.12)
    moving = warnings["static-not-still"]
    assert moving["motion_mm"] > 150 and moving["marker"] in walking.names
    assert moving["motion_mm"] == result.summary["static"]["motion"]["p95_mm"]
    bent = warnings["bent-static"]
    assert abs(result.summary["static"]["solved_deg"][bent["coordinate"]]) > 5.0
    gait = result.summary["gait"]
    (tmp_path / "files").mkdir()
    written = json.loads(write_kinematics(result, tmp_path / "files")["gait"].read_text())
    assert written["warnings"] == result.summary["warnings"] and written["curves"] == gait["curves"]
    assert written["expected_error"] == result.summary["expected_error"]


def _invoke(*args):
    return runner.invoke(app, ["kinematics", *map(str, args)], catch_exceptions=False)


def test_the_command_writes_its_files(rris, tmp_path):
    walking, static = rris
    write_trc(walking, tmp_path / "walk.trc")
    write_trc(static, tmp_path / "static.trc")
    out = tmp_path / "out"
    result = _invoke(tmp_path / "walk.trc", "-o", out, "--static", tmp_path / "static.trc", "--height-m", 1.7,
                     "--mass-kg", 65, "--ground-truth", tmp_path / "walk.trc", "--ground-truth-static",
                     tmp_path / "static.trc")
    assert result.exit_code == 0, result.output
    for name in ("ik.mot", "ik.trc", "scaled.osim", "summary.json", "gait.json", "plots/angles.png"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    # ik.trc holds the markers IK solved: in OpenSim's axes (Y up), the walk turned to progress along +X
    solved = read_trc(out / "ik.trc", y_up=False).select(["RASIS", "LASIS", "RPSIS", "LPSIS"]).points.mean(axis=1)
    travel = solved[-1] - solved[0]
    assert summary["heading"]["source"] == "travel" and travel[0] > 0.5 and abs(travel[2]) < 0.05 * travel[0], travel
    assert summary["coordinates"]["hip_flexion_r"]["rmse_deg"] == pytest.approx(0.0, abs=1e-3)
    knee = summary["expected_error"]["per_coordinate"]["knee_angle_r"]["rmse_deg"]
    assert f"expected error of the angles: {summary['expected_error']['mean_rmse_deg']:.1f}° mean RMSE (knees " \
           f"{knee:.1f}°" in result.output
    # the one warning, RRIS's static lasting 0.39 s (under OpenCap's 1 s), is printed
    assert re.findall(r"warning \[([a-z-]+)\]", result.output) == ["static-too-short"], result.output
    assert json.loads((out / "gait.json").read_text())["expected_error"] == summary["expected_error"]
    assert "<ScaleTool" not in (out / "scaled.osim").read_text() and "RFLE" in (out / "scaled.osim").read_text()


def test_bad_input_fails_cleanly_and_writes_nothing(rris, tmp_path):
    walking, static = rris
    write_trc(static, tmp_path / "static.trc")
    no_knee = Trajectories(walking.points[:, [i for i, n in enumerate(walking.names) if n != "RFLE"]],
                           tuple(n for n in walking.names if n != "RFLE"), walking.frame_rate, walking.time_s)
    write_trc(no_knee, tmp_path / "no_knee.trc")
    write_trc(_short(walking, 5), tmp_path / "short.trc")
    write_trc(walking, tmp_path / "walk.trc")
    gappy = static.points.copy()
    gappy[0::2, static.index("RFLE")] = np.nan       # a static trial never complete at once
    gappy[1::2, static.index("LFLE")] = np.nan
    write_trc(Trajectories(gappy, static.names, static.frame_rate, static.time_s), tmp_path / "gappy.trc")
    cases = {
        "missing-markers": ["no_knee.trc", "--static", "static.trc", "--height-m", 1.7, "--mass-kg", 65],
        "invalid-trajectories": ["short.trc", "--static", "static.trc", "--height-m", 1.7, "--mass-kg", 65],
        "invalid-subject": ["walk.trc", "--static", "static.trc", "--mass-kg", 65],
        "no-static-pose": ["walk.trc", "--static", "gappy.trc", "--height-m", 1.7, "--mass-kg", 65],
    }
    for problem, args in cases.items():
        out = tmp_path / f"out-{problem}"
        args = [tmp_path / a if str(a).endswith(".trc") else a for a in args]
        result = _invoke(args[0], "-o", out, *args[1:])
        assert result.exit_code == 2, (problem, result.output)
        assert f"error [{problem}]" in result.output, result.output
        assert not out.exists()
    assert "RFLE" in _invoke(tmp_path / "no_knee.trc", "-o", tmp_path / "x", "--static", tmp_path / "static.trc",
                             "--height-m", 1.7, "--mass-kg", 65).output


def test_the_peers_body25b_triangulation_goes_through_the_body25b_marker_set(shared_data, tmp_path):
    trc = shared_data / "video" / "pose2sim-demo" / "reference" / "pose2sim-body25b-triangulated.trc"
    out = tmp_path / "out"
    result = _invoke(trc, "-o", out, "--static", trc, "--y-up", "--height-m", 1.72, "--mass-kg", 70)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["marker_set"] == "body25b" and summary["frames"] == 100
    assert {"walking", "note", "events", "spatiotemporal", "curves"} <= set(summary["gait"])
    assert summary["ik_residuals_mm"]["mean"] < 40.0
