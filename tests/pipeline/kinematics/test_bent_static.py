"""A static trial with the knees bent is detected from its markers (issue #29): the MarkerPlacer holds the knee
at 0° and solves any bent static as ≈ 0°, so the check measures the static posture from the markers before IK.

The bent static is a REAL frame of RRIS walking held for 1 s: frame 264, the right leg's pre-swing (heel off,
toe still down), knee flexed ≈ 21° by marker-based IK of the walk scaled from the real upright static. This
subject's stance knee reads ≤ 7° by that IK from heel strike to heel off, so no loading-response frame is bent
15–25°.
"""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.core.kinematics import Subject
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.pipeline.kinematics.run import run_kinematics

SUBJECT = Subject(1.70, 65.0)
#: The walk's frame taken as the bent static, and the IK window around it (frames).
BENT_FRAME = 264
WINDOW = (BENT_FRAME - 10, BENT_FRAME + 10)


@pytest.fixture(scope="module")
def walk_and_bent(shared_data, tmp_path_factory):
    """(the walk's window scaled from the upright static, the same window scaled from the bent static)."""
    work = tmp_path_factory.mktemp("bent-static")
    walking = read_ground_truth(shared_data / "mocap" / "rris-walking.tsv")
    upright = read_ground_truth(shared_data / "mocap" / "rris-static.tsv")
    held = np.repeat(walking.points[BENT_FRAME:BENT_FRAME + 1], int(walking.frame_rate), axis=0)
    bent = Trajectories(held, walking.names, walking.frame_rate)
    results = []
    for label, static in (("upright", upright), ("bent", bent)):
        (work / label).mkdir()
        results.append(run_kinematics(walking.frames(*WINDOW), SUBJECT, static=static, work=work / label))
    return results


def test_the_upright_static_reads_upright(walk_and_bent):
    upright, _ = walk_and_bent
    # the only warning: the static lasts 0.39 s (OpenCap takes at least 1 s)
    assert [w["type"] for w in upright.summary["warnings"]] == ["static-too-short"], upright.summary["warnings"]
    widths = upright.summary["static"]["pelvis_widths_mm"]
    assert all(abs(widths["static"][w] - widths["trial"][w]) < 5.0 for w in ("ASIS", "PSIS")), widths


def test_a_static_with_the_knee_bent_is_warned_about_naming_the_knee_and_its_angle(walk_and_bent):
    upright, bent = walk_and_bent
    ik_knee = float(upright.ik.angles.column("knee_angle_r")[BENT_FRAME - WINDOW[0]])
    assert 15.0 <= ik_knee <= 25.0, ik_knee
    warnings = {w["coordinate"]: w for w in bent.summary["warnings"] if w["type"] == "bent-static"}
    knee = warnings.get("knee_angle_r")
    assert knee is not None and knee["source"] == "measured", bent.summary["warnings"]
    assert "right knee flexed" in knee["detail"] and "less flexion" in knee["detail"], knee["detail"]
    # the measured angle is the markers' own: the upright static reads 13.6° with these markers, and the bend
    # beyond it is the frame's knee flexion by IK (whose zero is that static)
    upright_knee = upright.summary["static"]["measured_deg"]["knee_angle_r"]
    assert knee["angle_deg"] - upright_knee == pytest.approx(ik_knee, abs=4.0), (knee, upright_knee, ik_knee)
    # what is done: warned, not refused; the held neutral solves the bent pose as ≈ 0°, so the walk's knee
    # reads about the bend less
    assert abs(bent.summary["static"]["solved_deg"]["knee_angle_r"]) < 5.0
    shift = upright.ik.angles.column("knee_angle_r") - bent.ik.angles.column("knee_angle_r")
    assert np.median(shift) == pytest.approx(ik_knee, abs=5.0), (np.median(shift), ik_knee)
