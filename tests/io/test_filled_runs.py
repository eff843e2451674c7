"""Filled samples (a temporal model's bridged gaps) survive every marker file format (issue 18)."""

import ezc3d
import numpy as np
import pytest

from anatomocap.core.errors import InvalidTrajectories
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.filled_runs import parse_run_strings, run_strings
from anatomocap.io.markers import read_markers, write_markers

RUNS = [{"marker": "RASIS", "first_frame": 2, "last_frame": 4},
        {"marker": "L FLE", "first_frame": 7, "last_frame": 7}]


def _trajectories(runs):
    points = np.random.default_rng(0).normal(size=(10, 2, 3))
    return Trajectories(points, ("RASIS", "L FLE"), 50.0, metadata={"simulated": True, "filled": runs})


@pytest.mark.parametrize("suffix", [".trc", ".csv", ".c3d"])
def test_filled_runs_round_trip(tmp_path, suffix):
    path = tmp_path / f"markers{suffix}"
    write_markers(_trajectories(RUNS), path)
    back = read_markers(path)
    assert back.metadata["filled"] == RUNS
    assert back.metadata["simulated"] is True
    np.testing.assert_allclose(back.points, _trajectories(RUNS).points, atol=1e-6)


@pytest.mark.parametrize("suffix", [".trc", ".csv", ".c3d"])
def test_files_without_fills_carry_no_flag(tmp_path, suffix):
    path = tmp_path / f"markers{suffix}"
    write_markers(_trajectories([]), path)
    assert "filled" not in read_markers(path).metadata


def test_where_each_format_writes_the_flag(tmp_path):
    write_markers(_trajectories(RUNS), tmp_path / "m.trc")
    write_markers(_trajectories(RUNS), tmp_path / "m.csv")
    write_markers(_trajectories(RUNS), tmp_path / "m.c3d")
    first = (tmp_path / "m.trc").read_text().splitlines()[0].split("\t")
    assert first[4:] == ["SIMULATED", "FILLED=RASIS:2-4;L FLE:7-7"]
    assert "# FILLED RASIS:2-4;L FLE:7-7" in (tmp_path / "m.csv").read_text().splitlines()
    parameter = ezc3d.c3d(str(tmp_path / "m.c3d"))["parameters"]["ANATOMOCAP"]["FILLED"]["value"]
    assert [v.strip() for v in parameter] == ["RASIS:2-4", "L FLE:7-7"]


def test_bad_entries_are_named():
    with pytest.raises(InvalidTrajectories, match="NAME:FIRST-LAST"):
        parse_run_strings(["RASIS:4-2"], "m.trc")
    with pytest.raises(InvalidTrajectories, match="cannot hold"):
        run_strings([{"marker": "A;B", "first_frame": 0, "last_frame": 1}])
