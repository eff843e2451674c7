"""One camera frame of a marker-based session made into a training image and its annotation.

For video frame k of camera c (paper §III-B, in this order):

1. the subject's 67-keypoint labels at k's mid-exposure (:func:`~.labels.label_session`);
2. the subject's silhouette box (:func:`~.boxes.silhouette_box`); a view whose box is empty, or with fewer
   than ``min_keypoints`` labelled keypoints, gives no sample;
3. the removal mask of every *physical* marker in view — all markers of the recording, clusters and extras
   included, not only RRIS40, since all of them show in the image — inpainted (:mod:`~.removal`);
4. other people (boxes from any person detector, those overlapping the subject's box by IoU ≥
   ``subject_iou`` being the subject itself) blurred, never inside the subject's box (:mod:`~.blur`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anatomocap.core.camera import Camera
from anatomocap.core.config import CheckedConfig, integer, number
from anatomocap.core.dataset.blur import BlurConfig, blur_others
from anatomocap.core.dataset.boxes import BoxConfig, silhouette_box
from anatomocap.core.dataset.coco import Annotation, annotation_keypoints
from anatomocap.core.dataset.labels import LabelConfig, ViewLabels
from anatomocap.core.dataset.removal import Inpainter, MarkerMaskConfig, OpenCVInpainter, markers_mask, remove_markers
from anatomocap.core.errors import InvalidConfig


@dataclass(frozen=True)
class DatasetConfig(CheckedConfig, what="dataset"):
    """Everything that decides a dataset's content (stored with it).

    Attributes:
        labels, marker_mask, blur, box: the steps' parameters.
        inpainting: ``"telea"`` or ``"ns"`` (OpenCV); a learned inpainter is passed to :func:`prepare_frame`.
        inpaint_radius_px: OpenCV's inpainting neighbourhood.
        frame_step: every n-th video frame is used.
        min_keypoints: views with fewer labelled keypoints give no sample.
        subject_iou: a detected person overlapping the subject's box this much is the subject.
    """

    labels: LabelConfig = field(default_factory=LabelConfig)
    marker_mask: MarkerMaskConfig = field(default_factory=MarkerMaskConfig)
    blur: BlurConfig = field(default_factory=BlurConfig)
    box: BoxConfig = field(default_factory=BoxConfig)
    inpainting: str = "telea"
    inpaint_radius_px: float = 3.0
    frame_step: int = integer(1, at_least=1)
    min_keypoints: int = integer(4, at_least=1)
    subject_iou: float = number(0.5, above=0, at_most=1)

    def check(self) -> None:
        self.inpainter()  # OpenCVInpainter refuses an unknown method or a radius <= 0

    def inpainter(self) -> Inpainter:
        return OpenCVInpainter(self.inpaint_radius_px, self.inpainting)


def box_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boxes (x1, y1, x2, y2)."""
    width = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    height = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = width * height
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


def prepare_frame(image: np.ndarray, camera: Camera, view: ViewLabels, frame: int, points67_world: np.ndarray,
                  physical_px: np.ndarray, physical_depth_m: np.ndarray, config: DatasetConfig = DatasetConfig(), *,
                  people_boxes_px: np.ndarray | None = None, inpainter: Inpainter | None = None,
                  ) -> tuple[np.ndarray, Annotation] | None:
    """The training image and annotation of one camera frame (module docstring), or None without a sample.

    Args:
        image: (H, W, 3) uint8, the camera's frame ``frame`` (RGB or BGR: channels are left as they are).
        camera: the camera.
        view: the camera's labels (:class:`~.labels.ViewLabels`).
        frame: the frame index into ``view``.
        points67_world: (67, 3) metres at this frame (for the silhouette box).
        physical_px: (M, 2) every physical marker projected at this frame, NaN where not in view.
        physical_depth_m: (M,) their depths.
        config: the dataset's parameters.
        people_boxes_px: (P, 4) people found by a person detector in this image, or None.
        inpainter: a plug-in; by default the config's OpenCV inpainting.

    Raises:
        InvalidConfig: an image of another size than the calibrated camera.
    """
    width, height = camera.size_px
    if image.shape[:2] != (height, width):
        raise InvalidConfig(f"camera {camera.name!r}: frame {frame} is {image.shape[1]}x{image.shape[0]}, the "
                            f"calibration {width}x{height}", camera=camera.name, frame=int(frame))
    flags = view.visibility[frame]
    if int(np.sum(flags > 0)) < config.min_keypoints:
        return None
    box = silhouette_box(camera, points67_world, config.box)
    if box is None:
        return None
    mask = markers_mask(camera, physical_px, physical_depth_m, config.marker_mask)
    cleaned = remove_markers(image, mask, inpainter or config.inpainter())
    if people_boxes_px is not None and len(people_boxes_px):
        others = [b for b in np.asarray(people_boxes_px, dtype=np.float64).reshape(-1, 4)
                  if box_iou(b, box) < config.subject_iou]
        cleaned = blur_others(cleaned, np.array(others).reshape(-1, 4), box, config.blur)
    annotation = Annotation(keypoints=annotation_keypoints(view.keypoints_px[frame], flags), box_px=box)
    return cleaned, annotation
