import numpy as np
import pytest

from anatomocap.core.label_swaps import LabelSwap, find_label_swaps, repair_label_swaps
from anatomocap.io.ground_truth import read_ground_truth


@pytest.fixture(scope="module")
def walking(shared_data):
    return read_ground_truth(shared_data / "mocap" / "rris-walking.tsv")


def _exchanged(markers, a, b, frames):
    points = markers.points.copy()
    i, j = markers.index(a), markers.index(b)
    points[frames, i], points[frames, j] = markers.points[frames, j], markers.points[frames, i]
    return markers.with_points(points)


@pytest.mark.parametrize("name", ["rris-walking.tsv", "rris-static.tsv", "biobuddy-static.c3d", "bmc-walk1.trc"])
def test_clean_recordings_have_no_swap(shared_data, name):
    truth = read_ground_truth(shared_data / "mocap" / name, repair_swaps=False)
    assert find_label_swaps(truth) == []


def test_the_biobuddy_knee_swap_is_found_and_repaired(shared_data):
    path = shared_data / "mocap" / "biobuddy-right-hip.c3d"
    raw = read_ground_truth(path, repair_swaps=False)
    assert find_label_swaps(raw) == [LabelSwap("RFLE", "RFME", 732, 1690)]
    truth = read_ground_truth(path)
    assert truth.metadata["label_swaps"] == ["RFLE and RFME exchanged in frames 732–1689"]
    # Unrepaired, RFLE jumps by the epicondyles' separation between frames 731 and 732; repaired, it moves on.
    step = lambda markers: np.linalg.norm(markers.marker("RFLE")[732] - markers.marker("RFLE")[731])  # noqa: E731
    assert step(raw) > 0.08 and step(truth) < 0.01
    assert np.array_equal(truth.marker("RFME")[732:], raw.marker("RFLE")[732:])
    assert np.array_equal(truth.marker("RFLE")[:732], raw.marker("RFLE")[:732])


def test_an_exchange_in_the_middle_and_after_a_gap(walking):
    swapped = _exchanged(walking, "RFAL", "RTAM", slice(300, 500))
    assert find_label_swaps(swapped) == [LabelSwap("RFAL", "RTAM", 300, 500)]
    repaired, swaps = repair_label_swaps(swapped)
    assert len(swaps) == 1 and np.array_equal(repaired.points, walking.points, equal_nan=True)

    points = walking.points.copy()
    points[100:110, walking.index("LFLE")] = np.nan  # the label is lost, and comes back on the other marker
    gapped = _exchanged(walking.with_points(points), "LFLE", "LFME", slice(110, walking.n_frames))
    assert find_label_swaps(gapped) == [LabelSwap("LFLE", "LFME", 110, walking.n_frames)]


def test_without_the_pelvis_nothing_is_judged(walking):
    swapped = _exchanged(walking, "RFLE", "RFME", slice(0, walking.n_frames))
    assert find_label_swaps(swapped.select([n for n in walking.names if n != "LASIS"])) == []
    assert find_label_swaps(swapped) == [LabelSwap("RFLE", "RFME", 0, walking.n_frames)]
