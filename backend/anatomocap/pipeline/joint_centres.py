"""The joint-centres stage: the 12 joint centres (ALGORITHMS.md §4) of a trial's markers, in memory and on
files, shared by the CLI and the workers."""

from __future__ import annotations

import os

from anatomocap.core.joint_centres import JointCentreConfig, joint_centres_from
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.markers import read_markers, write_markers
from anatomocap.pipeline.augment import augmented_joint_centres


def run(markers: Trajectories, config: JointCentreConfig | None = None) -> Trajectories:
    """The 12 joint centres (F, 12, 3) metres of ``markers``: from augmented markers (their metadata has
    ``marker_sources``) with the augmenter's shoulders (``augment.augmented_joint_centres``); else from the
    RRIS40 landmarks when the markers have them, otherwise the triangulated wild joint keypoints (a MediaPipe
    trial; the metadata's ``joint_centres.note`` says so)."""
    config = config or JointCentreConfig()
    if "marker_sources" in markers.metadata:
        return augmented_joint_centres(markers, config)[0]
    return joint_centres_from(markers, config)


def joint_centres_files(markers_path: str | os.PathLike, output_path: str | os.PathLike, *,
                        config: JointCentreConfig | None = None, y_up: bool = False) -> Trajectories:
    """Compute the joint centres (:func:`run`) of a markers file and write them (TRC, C3D or CSV)."""
    centres = run(read_markers(markers_path), config)
    write_markers(centres, output_path, y_up=y_up)
    return centres
