"""Strategic against plain weighted triangulation on simulated scenes from real mocap (issue: must show).

Scenes: the RRIS walking trial and the procedural subject, each with three seeds of the default detector
corruption, seen by a fitted 8-camera ring. Errors are pooled over markers, frames and seeds.
"""

from __future__ import annotations

import pytest

from anatomocap.benchmarks.accuracy import pooled_errors
from anatomocap.pipeline.simulate import PROCEDURAL

SEEDS = (0, 1, 2)


def _pooled(source):
    return pooled_errors(source, SEEDS)[0]


def _check(stats):
    strategic, weighted = stats["strategic"], stats["weighted"]
    assert strategic.coverage >= 0.99
    assert strategic.mean_m * 2.0 <= weighted.mean_m
    assert strategic.p95_m * 3.0 <= weighted.p95_m
    assert strategic.median_m < weighted.median_m
    assert strategic.auc > weighted.auc
    assert strategic.mean_m < 0.010


@pytest.mark.slow
def test_rris_walking(shared_data):
    _check(_pooled(str(shared_data / "mocap" / "rris-walking.tsv")))


@pytest.mark.slow
def test_procedural_subject():
    _check(_pooled(PROCEDURAL))
