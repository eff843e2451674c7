"""The numbers of a session report from its trials' gait reports: pooled mean ± SD over cycles, the left/right
symmetry index, the reference band and the minimal detectable change.

The gait reports are ``core.gait``'s documents (as ``pipeline.kinematics.run.gait_report`` writes them to
``gait.json``): ``spatiotemporal`` {right, left: {parameter: {mean, sd, n}}} and ``curves`` {coordinate:
{right, left: {mean_deg[101], sd_deg[101], cycles}}}; the rows this module makes keep their decimals (6 for
parameters, 4 for curves), so that one trial's row equals its own gait report.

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
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from anatomocap.core.gait import SIDES

#: z of a two-sided 95 % interval.
Z95 = 1.959964
#: The spatiotemporal parameters in the report's order: gait report name → (label, unit).
PARAMETERS = {
    "cadence_steps_per_min": ("Cadence", "steps/min"),
    "speed_m_s": ("Walking speed", "m/s"),
    "stride_time_s": ("Stride time", "s"),
    "stride_length_m": ("Stride length", "m"),
    "step_length_m": ("Step length", "m"),
    "stance_share_percent": ("Stance", "%"),
}
#: The cycle curves of a report: gait report name → (label, joint, plane).
CURVES = {
    "pelvis_tilt": ("Pelvic tilt", "pelvis", "sagittal"),
    "pelvis_list": ("Pelvic obliquity", "pelvis", "frontal"),
    "pelvis_rotation": ("Pelvic rotation", "pelvis", "transverse"),
    "hip_flexion": ("Hip flexion", "hip", "sagittal"),
    "hip_adduction": ("Hip adduction", "hip", "frontal"),
    "hip_rotation": ("Hip rotation", "hip", "transverse"),
    "knee_angle": ("Knee flexion", "knee", "sagittal"),
    "ankle_angle": ("Ankle dorsiflexion", "ankle", "sagittal"),
}
#: Decimals of the gait report (``core.gait``): parameters and curves.
PARAMETER_DECIMALS, CURVE_DECIMALS = 6, 4
Gait = Mapping[str, Any]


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


def _rounded(pooled: Pooled | None, decimals: int, curve: bool = False) -> dict[str, Any] | None:
    if pooled is None:
        return None
    if curve:
        return {"mean_deg": [round(float(v), decimals) for v in pooled.mean],
                "sd_deg": [round(float(v), decimals) for v in pooled.sd], "cycles": pooled.n}
    return {"mean": round(float(pooled.mean), decimals), "sd": round(float(pooled.sd), decimals), "n": pooled.n}


def _side_stats(gaits: Iterable[Gait], name: str, side: str) -> list[tuple[float, float, int]]:
    stats = ((g["spatiotemporal"][side] or {}).get(name) for g in gaits)
    return [(s["mean"], s["sd"], s["n"]) for s in stats if s]


def _curve_groups(gaits: Iterable[Gait], coordinate: str, sides: Sequence[str]) -> list[tuple]:
    groups = []
    for g in gaits:
        entry = g["curves"].get(coordinate) or {}
        groups += [(c["mean_deg"], c["sd_deg"], c["cycles"]) for c in (entry.get(s) for s in sides) if c]
    return groups


def parameter_rows(gaits: Sequence[Gait]) -> list[dict[str, Any]]:
    """Per parameter of :data:`PARAMETERS`: {name, label, unit, right, left ({mean, sd, n} over the cycles of
    all ``gaits``, or None), symmetry_index_percent (of the means, 2 decimals, or None)}."""
    rows = []
    for name, (label, unit) in PARAMETERS.items():
        sides = {side: _rounded(pool(_side_stats(gaits, name, side)), PARAMETER_DECIMALS) for side in SIDES}
        symmetry = symmetry_index(*[None if sides[side] is None else sides[side]["mean"] for side in SIDES])
        rows.append({"name": name, "label": label, "unit": unit, **sides,
                     "symmetry_index_percent": None if symmetry is None else round(symmetry, 2)})
    return rows


def curve_sets(gaits: Sequence[Gait], bands: Mapping[str, Mapping[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Per coordinate of :data:`CURVES` that ``gaits`` have: {coordinate, label, joint, plane, right, left
    ({mean_deg, sd_deg, cycles} over the cycles of all ``gaits``, or None), reference_band,
    reference_band_by_side (from ``bands``, :func:`reference_bands`' result; none without)}."""
    result = []
    for coordinate, (label, joint, plane) in CURVES.items():
        sides = {side: _rounded(pool(_curve_groups(gaits, coordinate, (side,))), CURVE_DECIMALS, curve=True)
                 for side in SIDES}
        if sides["right"] is None and sides["left"] is None:
            continue
        band = (bands or {}).get(coordinate, {})
        result.append({"coordinate": coordinate, "label": label, "joint": joint, "plane": plane, **sides,
                       "reference_band": band.get("both"), "reference_band_by_side": band.get("by_side", {})})
    return result


def _band(sessions: Sequence[Sequence[Gait]], coordinate: str, sides: Sequence[str]) -> dict[str, Any] | None:
    per_session = [_curve_groups(gaits, coordinate, sides) for gaits in sessions]
    pooled = pool([c for cycles in per_session for c in cycles])
    if pooled is None:
        return None
    return {**_rounded(pooled, CURVE_DECIMALS, curve=True), "sessions": sum(1 for c in per_session if c)}


def reference_bands(sessions: Sequence[Sequence[Gait]]) -> dict[str, dict[str, Any]]:
    """The reference group's bands by coordinate, from its sessions' gait reports: ``both`` (the cycles of
    both sides pooled; None for the pelvis, whose two sides' cycles are one signal cut at different heel
    strikes) and ``by_side`` {right, left}: each {mean_deg, sd_deg, cycles, sessions (contributing)}."""
    bands = {}
    for coordinate, (_, joint, _) in CURVES.items():
        by_side = {side: band for side in SIDES if (band := _band(sessions, coordinate, (side,)))}
        if by_side:
            bands[coordinate] = {"both": None if joint == "pelvis" else _band(sessions, coordinate, SIDES),
                                 "by_side": by_side}
    return bands


def parameter_differences(this: Sequence[Mapping[str, Any]], other: Sequence[Mapping[str, Any]],
                          repeated: Sequence[Sequence[Gait]],
                          benchmark_mdc: Mapping[str, float]) -> tuple[list[dict[str, Any]], int]:
    """(rows, degrees of freedom): per parameter and side, this − other of two :func:`parameter_rows`, with
    the MDC95 and whether |difference| exceeds it.

    The MDC of a parameter and side is from the repeated trials in ``repeated`` (sessions, each its trials'
    gait reports; a trial's mean is one measurement, :func:`standard_error_of_measurement`), else from
    ``benchmark_mdc`` {parameter: MDC}, else none (``mdc_source`` lab-repeated-trials, benchmark,
    unavailable). The degrees of freedom: the most any row's SEM had (0 without repeated trials)."""
    others = {row["name"]: row for row in other}
    rows, dof = [], 0
    for row in this:
        name = row["name"]
        for side in SIDES:
            sem = standard_error_of_measurement([[m for m, _, _ in _side_stats(gaits, name, side)]
                                                 for gaits in repeated])
            if sem is not None:
                mdc, source, dof = minimal_detectable_change(sem[0]), "lab-repeated-trials", max(dof, sem[1])
            elif name in benchmark_mdc:
                mdc, source = benchmark_mdc[name], "benchmark"
            else:
                mdc, source = None, "unavailable"
            a = None if row[side] is None else row[side]["mean"]
            b = None if others[name][side] is None else others[name][side]["mean"]
            difference = None if a is None or b is None else round(a - b, PARAMETER_DECIMALS)
            rows.append({"name": name, "side": side, "unit": row["unit"], "this": a, "other": b,
                         "difference": difference, "mdc": None if mdc is None else round(mdc, PARAMETER_DECIMALS),
                         "mdc_source": source,
                         "exceeds_mdc": None if difference is None or mdc is None else abs(difference) > mdc})
    return rows, dof
