"""Marker-based ground truth: read a C3D, TRC or Qualisys TSV recording and name its markers in RRIS40.

Positions stay in the recording's own world frame (the frame a mocap-assisted calibration is expressed in);
nothing is rotated. Labels are mapped with ``anatomocap.core.markerset.map_labels``; which source labels
are only approximate equivalents (``markerset.APPROXIMATE``, MARKERSET.md's ``≈``) is recorded in the
metadata so that reports can say so. Lateral/medial knee and ankle markers whose labels the mocap software
exchanged part-way through are exchanged back (``core.label_swaps``) and the repair recorded.
"""

from __future__ import annotations

import os
from pathlib import Path

from anatomocap.core import markerset
from anatomocap.core.errors import InvalidTrajectories, UnknownMarkers
from anatomocap.core.label_swaps import repair_label_swaps
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.c3d import read_c3d
from anatomocap.io.qualisys_tsv import read_qualisys_tsv
from anatomocap.io.trc import read_trc

#: Readers by file suffix (lower case).
READERS = {".c3d": read_c3d, ".trc": read_trc, ".tsv": read_qualisys_tsv}


def read_ground_truth(path: str | os.PathLike, marker_set: str = "auto",
                      strict: bool = False, repair_swaps: bool = True) -> Trajectories:
    """Read a marker-based recording and keep the markers that map to RRIS40, under their RRIS40 labels.

    Args:
        path: a ``.c3d``, ``.trc`` or ``.tsv`` (Qualisys) file.
        marker_set: a key of ``markerset.NAME_MAPS``, or ``"auto"`` for the map that covers most labels.
        strict: fail if any label of the recording does not map (by default clusters and extras are dropped).
        repair_swaps: exchange back the labels of pairs ``core.label_swaps`` finds exchanged.

    Returns:
        (F, K, 3) metres for the K mapped markers, in RRIS40 order, named by their RRIS40 labels; timing from
        the file. Metadata adds ``marker_set`` (the map used), ``source_labels`` ({RRIS40 label: file label}),
        ``approximate`` (RRIS40 labels whose source is an approximate equivalent), ``unmapped_labels`` and
        ``label_swaps`` (what was exchanged back: ``LabelSwap.describe()`` of each, in file frames).

    Raises:
        InvalidTrajectories: an unsupported suffix, a file that cannot be read (corrupt, truncated), or two
            labels mapping to the same RRIS40 marker.
        UnknownMarkers: an unknown ``marker_set``; no label maps; ``strict`` and some labels do not map.
    """
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise InvalidTrajectories(
            f"{path}: unsupported ground-truth format {path.suffix!r}; expected one of {sorted(READERS)}",
            source=str(path), suffix=path.suffix)
    recording = reader(path)
    labels = list(recording.names)
    chosen = markerset.resolve_marker_set(labels, marker_set)
    try:
        mapping = markerset.map_labels(labels, chosen, strict=strict)
    except UnknownMarkers as exc:
        raise UnknownMarkers(f"{path}: {exc.detail}", source=str(path), **exc.fields) from exc
    by_target: dict[str, list[str]] = {}
    for label, target in mapping.items():
        by_target.setdefault(target, []).append(label)
    clashes = {target: labels for target, labels in by_target.items() if len(labels) > 1}
    if clashes:
        raise InvalidTrajectories(f"{path}: several labels map to the same RRIS40 marker: {clashes}",
                                  source=str(path), clashes=clashes)
    targets = [label for label in markerset.RRIS40_LABELS if label in by_target]
    sources = [by_target[target][0] for target in targets]
    approximate = markerset.APPROXIMATE.get(chosen, frozenset())
    metadata = {
        **recording.metadata,
        "marker_set": chosen,
        "source_labels": dict(zip(targets, sources, strict=True)),
        "approximate": [target for target, source in zip(targets, sources, strict=True)
                        if source in approximate],
        "unmapped_labels": [label for label in labels if label not in mapping],
    }
    points = recording.points[:, [recording.index(source) for source in sources]]
    markers = Trajectories(points, tuple(targets), recording.frame_rate, recording.time_s, metadata)
    swaps = []
    if repair_swaps:
        markers, swaps = repair_label_swaps(markers)
    markers.metadata["label_swaps"] = [swap.describe() for swap in swaps]
    return markers
