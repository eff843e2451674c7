"""Keypoint-to-marker augmentation: anatomical markers from triangulated wild keypoints.

- ``base``: the ``Augmenter`` interface and its ``AugmentedMarkers`` result;
- ``opencap``: OpenCap's LSTM augmenter v0.3 (ONNX, onnxruntime on the CPU), preprocessing as trained;
- ``inputs``: the model's input keypoints from our keypoint names (derived neck, mid-hip, small toes);
- ``segments``: the gap and segment policy (never NaN into the network);
- ``names``: OpenCap's marker names and the reviewed map to RRIS40.
"""

from anatomocap.core.augmentation.base import AugmentedMarkers, Augmenter, marker_sources

__all__ = ["AugmentedMarkers", "Augmenter", "marker_sources"]
