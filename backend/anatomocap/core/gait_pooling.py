"""The numbers of a session report from its trials' gait reports: pooled mean ± SD over cycles, the left/right
symmetry index and the minimal detectable change.

A trial's gait report (``core.gait``) gives each parameter and each cycle-curve point as (mean, SD with ddof 0,
n cycles). Pooling groups of cycles from their summaries is exact (the law of total variance): with N = Σ nᵢ,
M = Σ nᵢ mᵢ / N and V = Σ nᵢ (sᵢ² + (mᵢ − M)²) / N, which is the mean and the ddof-0 variance of all the cycles
together.

Symmetry index (Robinson, Herzog & Nigg 1987, J Manipulative Physiol Ther 10:172–176):
SI = 100 × (right − left) / ((right + left) / 2), percent; 0 is symmetric.

Minimal detectable change at 95 % (Weir 2005, J Strength Cond Res 19:231–240; Haley & Fragala-Pinkham 2006):
MDC95 = 1.96 × √2 × SEM, with the standard error of measurement SEM the within-subject SD of repeated
measurements: the pooled SD (ddof 1) of each group's values about its own mean.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: z of a two-sided 95 % interval.
Z95 = 1.959964


@dataclass(frozen=True)
class Pooled:
    """Mean and SD (ddof 0) over ``n`` values; ``mean`` and ``sd`` are scalars or (101,) cycle curves."""

    mean: np.ndarray
    sd: np.ndarray
    n: int


def pool(groups: Sequence[tuple[Sequence[float] | float, Sequence[float] | float, int]]) -> Pooled | None:
    """The mean and SD of all the values of ``groups``, each given as (mean, sd, n) (scalars or equal-length
    arrays); groups with n = 0 add nothing. ``None`` without any value."""
    groups = [(np.asarray(m, dtype=np.float64), np.asarray(s, dtype=np.float64), int(n)) for m, s, n in groups
              if n > 0]
    if not groups:
        return None
    total = sum(n for _, _, n in groups)
    mean = sum(n * m for m, _, n in groups) / total
    variance = sum(n * (s**2 + (m - mean) ** 2) for m, s, n in groups) / total
    return Pooled(mean, np.sqrt(np.maximum(variance, 0.0)), total)


def symmetry_index(right: float | None, left: float | None) -> float | None:
    """100 × (right − left) / ((right + left) / 2) percent; ``None`` without a side or where they sum to 0."""
    if right is None or left is None or right + left == 0:
        return None
    return 100.0 * (right - left) / ((right + left) / 2.0)


def standard_error_of_measurement(repeats: Sequence[Sequence[float]]) -> tuple[float, int] | None:
    """(SEM, degrees of freedom): the pooled within-group SD (ddof 1) of ``repeats``, each group the repeated
    measurements of one subject in one session. Groups with fewer than 2 values add nothing; ``None`` without
    a degree of freedom."""
    squares, dof = 0.0, 0
    for values in repeats:
        values = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
        if len(values) < 2:
            continue
        squares += float(((values - values.mean()) ** 2).sum())
        dof += len(values) - 1
    if dof == 0:
        return None
    return math.sqrt(squares / dof), dof


def minimal_detectable_change(sem: float) -> float:
    """MDC95 = 1.96 × √2 × SEM (same unit as ``sem``)."""
    return Z95 * math.sqrt(2.0) * sem
