"""Pooling cycle summaries, the symmetry index and the MDC against hand calculations and numpy on the raw
values (the oracle: the statistics of all the cycles concatenated)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anatomocap.core import gait_pooling


def test_pooled_summaries_are_the_statistics_of_all_cycles():
    rng = np.random.default_rng(0)
    trials = [rng.normal(loc, 2.0, size=(n, 101)) for loc, n in ((10.0, 3), (14.0, 5), (9.0, 1))]
    pooled = gait_pooling.pool([(t.mean(axis=0), t.std(axis=0), len(t)) for t in trials] + [(0.0, 0.0, 0)])
    everything = np.concatenate(trials)
    assert pooled.n == 9
    np.testing.assert_allclose(pooled.mean, everything.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(pooled.sd, everything.std(axis=0), atol=1e-12)


def test_pooling_scalars_by_hand_and_nothing_to_pool():
    # {1, 3} and {6}: mean 10/3, variance ((1-10/3)^2 + (3-10/3)^2 + (6-10/3)^2) / 3 = 38/9.
    pooled = gait_pooling.pool([(2.0, 1.0, 2), (6.0, 0.0, 1)])
    assert float(pooled.mean) == pytest.approx(10 / 3) and float(pooled.sd) == pytest.approx(math.sqrt(38 / 9))
    assert gait_pooling.pool([]) is None and gait_pooling.pool([(1.0, 0.0, 0)]) is None


def test_symmetry_index():
    assert gait_pooling.symmetry_index(1.1, 0.9) == pytest.approx(20.0)
    assert gait_pooling.symmetry_index(0.9, 1.1) == pytest.approx(-20.0)
    assert gait_pooling.symmetry_index(1.0, None) is None and gait_pooling.symmetry_index(1.0, -1.0) is None


def test_standard_error_of_measurement_and_mdc_by_hand():
    # Two sessions: {10, 12} (squares 2, 1 dof) and {20, 21, 25} (mean 22: 4 + 1 + 9 = 14, 2 dof); one value
    # alone adds nothing. SEM = sqrt(16 / 3).
    sem, dof = gait_pooling.standard_error_of_measurement([[10.0, 12.0], [20.0, 21.0, 25.0], [99.0]])
    assert dof == 3 and sem == pytest.approx(math.sqrt(16 / 3))
    assert gait_pooling.minimal_detectable_change(sem) == pytest.approx(1.959964 * math.sqrt(2) * math.sqrt(16 / 3))
    assert gait_pooling.standard_error_of_measurement([[1.0], []]) is None
