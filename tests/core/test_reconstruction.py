import pytest

from anatomocap.core.errors import InvalidConfig
from anatomocap.core.reconstruction import subset_triangulator
from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from


def test_subset_triangulator_rejects_an_unknown_method_at_once():
    scene = simulate_scene_from(PROCEDURAL, n_cameras=3, seed=0)
    with pytest.raises(InvalidConfig, match="magic"):
        subset_triangulator(scene.rig, scene.detections, "magic")
    points = subset_triangulator(scene.rig, scene.detections, "weighted")((0, 1))
    assert points.shape == (scene.detections.n_frames, len(scene.detections.keypoint_names), 3)
