"""Kinematics in the direction of progression: each trial is turned about the vertical to face the model's
forward axis before scaling and IK (``core.heading``). RRIS walks along the lab's X axis, which the Y-up TRC
maps to OpenSim's Z: unturned, ``pelvis_rotation`` read ≈ −90° and ``pelvis_list`` carried the sagittal angle."""

from __future__ import annotations

import numpy as np
import pytest

from anatomocap.io.ground_truth import read_ground_truth
from anatomocap.pipeline.kinematics import run
from anatomocap.pipeline.kinematics.run import reference_from_markers
from tests.pipeline.kinematics.test_static_neutral import SUBJECT

JOINTS = [f"{joint}_{side}" for side in "rl" for joint in ("hip_flexion", "hip_adduction", "hip_rotation",
                                                             "knee_angle", "ankle_angle")]


@pytest.fixture(scope="module")
def rris_turned_and_not(shared_data, tmp_path_factory):
    """Marker-based IK of RRIS's walk (static-trial scaling): {"turned": summary, "as recorded": summary}, the
    latter with the turn left out (the markers in the lab's axes, as before)."""
    walk = read_ground_truth(shared_data / "mocap" / "rris-walking.tsv")
    static = read_ground_truth(shared_data / "mocap" / "rris-static.tsv")
    summaries = {}
    with pytest.MonkeyPatch.context() as patch:
        for label in ("turned", "as recorded"):
            if label == "as recorded":
                patch.setattr(run, "turned", lambda markers, rotation_deg: markers)
            work = tmp_path_factory.mktemp(label.replace(" ", "-"))
            summaries[label] = reference_from_markers(walk, SUBJECT, static=static, work=work)[1]
    return summaries


def test_the_walk_is_turned_by_its_travel_and_the_static_by_its_facing(rris_turned_and_not):
    summary = rris_turned_and_not["turned"]
    assert summary["heading"]["source"] == "travel" and summary["heading"]["travel_m"] > 3.0
    assert abs(summary["heading"]["rotation_deg"] - 90.0) < 5.0, summary["heading"]      # it walks along lab +X
    assert summary["static"]["heading"]["source"] == "facing"


def test_joint_angles_do_not_change(rris_turned_and_not):
    turned, recorded = (rris_turned_and_not[k]["angles_deg"] for k in ("turned", "as recorded"))
    for joint in JOINTS:
        difference = np.asarray(turned[joint]) - np.asarray(recorded[joint])
        assert abs(difference.mean()) < 0.1 and np.sqrt(np.mean(difference ** 2)) < 0.3, (joint, difference)


def test_pelvis_tilt_is_the_sagittal_angle(rris_turned_and_not):
    turned, recorded = (rris_turned_and_not[k]["angles_deg"] for k in ("turned", "as recorded"))
    assert abs(np.mean(recorded["pelvis_rotation"]) + 90.0) < 15.0          # the lab's axes: facing OpenSim −Z
    assert abs(np.mean(turned["pelvis_rotation"])) < 15.0
    # walking +X turned to +Y (a quarter turn): pelvis_tilt carries what pelvis_list carried (sign reversed),
    # pelvis_list what pelvis_tilt carried
    rms = {pair: np.sqrt(np.mean((np.asarray(turned[pair[0]]) - sign * np.asarray(recorded[pair[1]])) ** 2))
           for pair, sign in ((("pelvis_tilt", "pelvis_list"), -1.0), (("pelvis_list", "pelvis_tilt"), 1.0))}
    assert all(value < 0.5 for value in rms.values()), rms
