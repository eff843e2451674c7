"""The augmenter interface: wild keypoints in, anatomical markers out, each marker labelled with its source.

Two implementations sit behind :class:`Augmenter`: OpenCap's LSTM v0.3 (``opencap.OpenCapAugmenter``) and a
lab's own placement on top of it (``core.augmenter_training.residual.ResidualAugmenter``, issues 19 and 29).
Both return :class:`AugmentedMarkers`, which says which markers were detected (the detector's keypoints,
passed through) and which augmented, and by which model (name and SHA-256).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

from anatomocap.core.trajectories import Trajectories

Source = Literal["detected", "augmented"]


@dataclass(frozen=True, eq=False)
class AugmentedMarkers:
    """The result of an augmentation.

    Attributes:
        markers: (F, M, 3) metres, the input's frames and world frame: the detected keypoints (their own
            names) then the augmented markers (RRIS40 labels where the landmark is the same, the model's own
            names otherwise); NaN where the input was missing beyond the gap limit. ``metadata`` carries
            ``marker_sources`` (:func:`marker_sources`).
        sources: {marker: ``"detected"`` | ``"augmented"``} for every marker of ``markers``.
        model: the augmenter's name, e.g. ``"opencap-lstm-v0.3"``.
        sha256: the model's checksum (hex).
        approximate: augmented RRIS40 labels whose model marker is only approximately that landmark.
        details: implementation facts for reports (segments, derived inputs, rates, policy), JSON-ready.
    """

    markers: Trajectories
    sources: dict[str, Source]
    model: str
    sha256: str
    approximate: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)

    @property
    def augmented_names(self) -> tuple[str, ...]:
        return tuple(name for name, source in self.sources.items() if source == "augmented")

    @property
    def detected_names(self) -> tuple[str, ...]:
        return tuple(name for name, source in self.sources.items() if source == "detected")

def marker_sources(model: str, sha256: str, sources: dict[str, Source], approximate=()) -> dict:
    """What exports and reports record of an augmentation: ``{"augmenter": {"name", "sha256"},
    "sources": {marker: "detected" | "augmented"}, "approximate": [RRIS40 labels]}``."""
    return {"augmenter": {"name": model, "sha256": sha256}, "sources": dict(sources),
            "approximate": list(approximate)}


@runtime_checkable
class Augmenter(Protocol):
    """Anything that turns triangulated wild keypoints into anatomical markers.

    Attributes:
        name: model name recorded in every output.
        sha256: checksum of the model's files (hex).
        marker_names: the augmented markers it gives (our output names).
    """

    name: str
    sha256: str
    marker_names: tuple[str, ...]

    def augment(self, keypoints: Trajectories, height_m: float, mass_kg: float) -> AugmentedMarkers:
        """Anatomical markers for the keypoints of one subject.

        Args:
            keypoints: (F, K, 3) metres, wild keypoint names (COCO-WholeBody or OpenPose), the world frame.
            height_m: the subject's height, metres.
            mass_kg: the subject's mass, kilograms.

        Raises:
            UnknownMarkers: a keypoint the model needs is missing (named).
            InvalidTrajectories: keypoints not in metres, or no usable frame at all.
            InvalidSubject: height or mass missing or implausible.
        """
        ...
