"""A lab's own augmenter on files: what ``anatomocap augmenter train`` and the benchmark run.

Marker-based recordings (C3D, TRC, Qualisys TSV, read with ``io.ground_truth`` and its name maps to RRIS40)
are put Z up (``core.vertical.to_z_up``), the wild keypoints are synthesised from their markers, the lab's
correction of OpenCap's augmenter is learnt (``core.augmenter_training``) and saved as a checksummed
checkpoint (``io.augmenter_checkpoint``) with its loss log beside it (``AUGMENTER.pt.losses.jsonl``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from anatomocap.core.augmenter_training.config import AugmenterTrainingConfig
from anatomocap.core.augmenter_training.data import (
    INPUT_KEYPOINTS,
    estimate_height_m,
    lab_marker_names,
    training_recording,
)
from anatomocap.core.augmenter_training.train import TrainedResidual, TrainingRecording, train_residual
from anatomocap.core.trajectories import Trajectories
from anatomocap.core.vertical import to_z_up
from anatomocap.io._files import atomic_path
from anatomocap.io.augmenter_checkpoint import save_augmenter
from anatomocap.io.augmenter_model import load_opencap_lstm
from anatomocap.io.ground_truth import read_ground_truth

#: Mass used when none is given: the model takes mass as an input, and recordings rarely carry it.
ASSUMED_MASS_KG = 70.0


@dataclass(frozen=True, eq=False)
class SubjectRecording:
    """A recording read for training: its markers (RRIS40 labels, metres, Z up) and the subject's measures."""

    path: Path
    markers: Trajectories
    height_m: float
    mass_kg: float
    height_estimated: bool


def read_recordings(paths: Sequence[str | os.PathLike], *, height_m: float | None = None,
                    mass_kg: float | None = None, marker_set: str = "auto") -> list[SubjectRecording]:
    """Read recordings for training; heights estimated from the markers where not given
    (``data.estimate_height_m``), the mass :data:`ASSUMED_MASS_KG` where not given.

    Raises:
        InvalidTrajectories, UnknownMarkers: an unreadable file or one with no RRIS40-mappable marker.
        InvalidDataset: no height given and none can be estimated.
    """
    out = []
    for path in paths:
        markers, _ = to_z_up(read_ground_truth(path, marker_set))
        height = height_m if height_m is not None else estimate_height_m(markers)
        out.append(SubjectRecording(Path(path), markers, float(height),
                                    float(mass_kg if mass_kg is not None else ASSUMED_MASS_KG), height_m is None))
    return out


def prepare(recordings: Sequence[SubjectRecording], marker_names: Sequence[str] | None = None
            ) -> tuple[list[TrainingRecording], tuple[str, ...]]:
    """Training recordings and the lab's marker set (every RRIS40 marker any recording has, unless given).

    Raises:
        UnknownMarkers: a recording lacks the markers the input keypoints are made from (named).
    """
    names = tuple(marker_names) if marker_names is not None else lab_marker_names([r.markers for r in recordings])
    return [training_recording(r.path.name, r.markers, names, r.height_m, r.mass_kg) for r in recordings], names


def train_files(recordings: Sequence[str | os.PathLike], output: str | os.PathLike, config: AugmenterTrainingConfig,
                *, static: Sequence[str | os.PathLike] = (), holdout: Sequence[str | os.PathLike] = (),
                height_m: float | None = None, mass_kg: float | None = None, marker_set: str = "auto",
                name: str | None = None, preset: str = "default",
                progress: Callable[[dict], None] | None = None) -> tuple[TrainedResidual, str]:
    """Learn a lab's correction of OpenCap's augmenter from recordings and write it; return it and the file's
    SHA-256.

    Args:
        recordings: dynamic marker-based trials. static: static trials, trained on as well.
        holdout: trials only measured (the loss log's held-out error), never trained on.
        output: the checkpoint; the loss log goes to ``output`` + ``.losses.jsonl``.

    Raises:
        InvalidDataset: too little data (the message says how much is needed), no height.
        UnknownMarkers: a recording without the markers the inputs need (named). InvalidTrajectories: a bad file.
    """
    training = read_recordings([*recordings, *static], height_m=height_m, mass_kg=mass_kg, marker_set=marker_set)
    held = read_recordings(holdout, height_m=height_m, mass_kg=mass_kg, marker_set=marker_set)
    train_set, markers = prepare(training)
    held_set, _ = prepare(held, markers) if held else ([], markers)
    trained = train_residual(train_set, INPUT_KEYPOINTS, markers, load_opencap_lstm(), config, holdout=held_set,
                             progress=progress)
    meta = {"preset": preset, "marker_set": sorted({r.markers.metadata.get("marker_set", "") for r in training}),
            "subjects": [{"recording": r.path.name, "height_m": r.height_m, "height_estimated": r.height_estimated,
                          "mass_kg": r.mass_kg, "mass_assumed": mass_kg is None} for r in training]}
    sha256 = save_augmenter(output, trained, name=name or Path(output).stem, meta=meta)
    with atomic_path(f"{output}.losses.jsonl") as tmp:
        tmp.write_text("".join(json.dumps(record) + "\n" for record in trained.log))
    return trained, sha256
