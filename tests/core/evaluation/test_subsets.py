import itertools

import numpy as np
import pytest

from anatomocap.core.errors import InvalidConfig, InvalidTrajectories
from anatomocap.core.evaluation.subsets import camera_combinations, camera_subset_study
from anatomocap.core.trajectories import Trajectories

CAMERAS = ("north", "east", "south", "west")


def _ground_truth(n_frames=6):
    rng = np.random.default_rng(3)
    return Trajectories(rng.normal(scale=0.3, size=(n_frames, 3, 3)), ("A", "B", "C"), 50.0)


def _offset_mm(combo):
    """A known error for each combination: 40 mm / size + 1 mm per index sum, along x."""
    return 40.0 / len(combo) + sum(combo)


def test_bookkeeping_against_brute_force():
    gt = _ground_truth()
    calls, progress = [], []

    def triangulate(combo):
        calls.append(combo)
        points = gt.points + np.array([_offset_mm(combo) / 1000.0, 0.0, 0.0])
        points = np.concatenate([points, np.zeros((gt.n_frames, 1, 3))], axis=1)  # RCAP: not in the GT
        if combo == (0, 1):
            return np.full_like(points, np.nan)  # reconstructs nothing: must rank worst
        if 3 in combo:
            points[0] = np.nan  # camera 3 loses frame 0
        return points

    study = camera_subset_study(triangulate, gt, CAMERAS, ("A", "B", "C", "RCAP"),
                                progress=lambda done, total: progress.append((done, total)))
    expected = [c for size in (2, 3, 4) for c in itertools.combinations(range(4), size)]
    assert calls == expected and len(expected) == 2 ** 4 - 4 - 1
    assert progress == [(i, 11) for i in range(1, 12)]
    assert study.marker_names == ("A", "B", "C")
    by_combo = {r.camera_indices: r for r in study.results}
    assert by_combo[(1, 2)].stats.mean_m * 1000 == pytest.approx(_offset_mm((1, 2)))
    assert by_combo[(1, 3)].stats.coverage == pytest.approx(5 / 6)
    assert by_combo[(0, 1)].stats.coverage == 0.0
    assert by_combo[(0, 2, 3)].camera_names == ("north", "south", "west")
    for summary in study.per_size:
        group = [c for c in expected if len(c) == summary.n_cameras]
        finite = [c for c in group if c != (0, 1)]
        assert summary.n_combinations == len(group)
        assert summary.best.camera_indices == min(finite, key=_offset_mm)
        worst = (0, 1) if summary.n_cameras == 2 else max(finite, key=_offset_mm)
        assert summary.worst.camera_indices == worst
    d = study.to_dict()
    assert [row["n_cameras"] for row in d["per_size"]] == [2, 3, 4]
    assert d["per_size"][0]["worst"]["mean_mm"] is None
    # Pairs other than (0, 1): (0, 2) has the smallest offset, 20 + 2 mm.
    assert d["per_size"][0]["best"]["cameras"] == [0, 2]
    assert d["per_size"][0]["best"]["camera_names"] == ["north", "south"]
    assert d["per_size"][0]["best"]["mean_mm"] == pytest.approx(22.0)
    assert len(d["combinations"]) == 11


def _weighted_ray_point(centres, directions):
    """Least-squares point of rays (paper eq. 2 with unit weights): (Σ Q_i)^-1 Σ Q_i C_i."""
    q = np.eye(3) - directions[..., :, None] * directions[..., None, :]
    return np.linalg.solve(q.sum(axis=-3), (q @ centres[..., None]).sum(axis=-3))[..., 0]


def test_opposite_cameras_are_the_worst_pair():
    """Four cameras on a 3 m ring looking in; 0.2 degree ray noise. Opposite pairs see depth worst (paper
    §IV-G), so the worst 2-camera combination is an opposite pair and the best an adjacent one."""
    rng = np.random.default_rng(11)
    angles = np.deg2rad([0.0, 90.0, 180.0, 270.0])
    centres = np.stack([3.0 * np.cos(angles), 3.0 * np.sin(angles), np.full(4, 1.7)], axis=1)
    gt = Trajectories(rng.uniform([-0.3, -0.3, 0.5], [0.3, 0.3, 1.5], size=(150, 4, 3)), tuple("ABCD"), 100.0)
    directions = gt.points[None] - centres[:, None, None]
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    directions += rng.normal(scale=np.deg2rad(0.2), size=directions.shape)
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)

    def triangulate(combo):
        idx = list(combo)
        c = np.broadcast_to(centres[idx][:, None, None], directions[idx].shape)
        return _weighted_ray_point(np.moveaxis(c, 0, -2), np.moveaxis(directions[idx], 0, -2))

    study = camera_subset_study(triangulate, gt, CAMERAS, gt.names)
    pairs = study.per_size[0]
    assert pairs.worst.camera_indices in {(0, 2), (1, 3)}
    assert pairs.best.camera_indices not in {(0, 2), (1, 3)}
    assert pairs.worst.stats.mean_m > 1.5 * pairs.best.stats.mean_m
    assert study.per_size[-1].best.stats.mean_m < pairs.best.stats.mean_m


def test_combination_counts_and_errors():
    assert len(camera_combinations(8)) == 247
    assert len(camera_combinations(8, 7)) == 9
    gt = _ground_truth()
    with pytest.raises(InvalidConfig):
        camera_subset_study(lambda c: gt.points, gt, ("only",), gt.names)
    with pytest.raises(InvalidConfig):
        camera_subset_study(lambda c: gt.points, gt, CAMERAS, gt.names, min_cameras=1)
    with pytest.raises(InvalidTrajectories) as info:
        camera_subset_study(lambda c: gt.points[:, :2], gt, CAMERAS, gt.names)
    assert info.value.fields["cameras"] == [0, 1] and "north" in info.value.detail
    with pytest.raises(InvalidTrajectories, match="none of the triangulated markers"):
        camera_subset_study(lambda c: gt.points, gt, CAMERAS, ("X", "Y", "Z"))
