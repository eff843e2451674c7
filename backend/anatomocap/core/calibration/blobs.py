"""The wand marker's blob in short-exposure frames (paper §III-A; ALGORITHMS.md §6).

With LEDs around each lens and a ~1 ms exposure the image is nearly black except for the retro-reflective
marker, a bright blob, and static bright things (lamps, reflections on metal). Per frame:

1. threshold the grey image (``intensity >= threshold``);
2. ignore the *static mask*: pixels bright in more than ``static_share`` of all frames of the video (the
   marker moves, a reflection does not), grown by ``mask_dilation_px`` so that a reflection's fringe does not
   count as a blob;
3. connected components (8-connected, ``cv2.connectedComponentsWithStats``); components smaller than
   ``min_area_px`` are sensor noise and ignored;
4. exactly one component left → its intensity-weighted centroid, weights ``intensity − threshold + 1`` (so
   the weights fall to ~0 at the blob's edge and the pixel grid's cut through the fringe hardly biases the
   centre); zero → ``no-blob``; several → ``several-blobs`` (the frame is rejected, never guessed); one larger
   than ``max_area_px`` → ``blob-too-large`` (a light switched on, a hand in the LED light).

Pixel convention: OpenCV's, (x, y) with the origin at the centre of the top-left pixel.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from anatomocap.core.config import CheckedConfig, integer, number
from anatomocap.core.errors import CalibrationFailed, InvalidConfig

#: Reasons per frame.
BLOB_FOUND = "ok"
NO_BLOB = "no-blob"
SEVERAL_BLOBS = "several-blobs"
BLOB_TOO_LARGE = "blob-too-large"
REASONS = (BLOB_FOUND, NO_BLOB, SEVERAL_BLOBS, BLOB_TOO_LARGE)


@dataclass(frozen=True)
class BlobConfig(CheckedConfig, what="blob detector"):
    """Parameters of the blob detector (see the module docstring).

    Attributes:
        threshold: grey level (0–255 for 8-bit frames) at or above which a pixel is bright.
        min_area_px: components with fewer pixels are noise.
        max_area_px: a single component with more pixels is not the marker.
        static_share: a pixel bright in more than this share of the frames is masked (0 < share < 1).
        mask_dilation_px: the static mask grows by this many pixels in every direction.
    """

    threshold: float = number(100.0, above=0)
    min_area_px: int = integer(3, at_least=1)
    max_area_px: int = integer(5000, at_least=1)
    static_share: float = number(0.5, above=0, below=1)
    mask_dilation_px: int = integer(3, at_least=0)

    def check(self) -> None:
        if self.min_area_px > self.max_area_px:
            raise InvalidConfig(f"need 1 <= min_area_px ({self.min_area_px}) <= max_area_px "
                                f"({self.max_area_px})", field="min_area_px")


@dataclass(frozen=True, eq=False)
class BlobDetections:
    """The blob of every frame of one camera's video.

    Attributes:
        camera: camera name (for messages).
        centroids_px: (F, 2) blob centre, NaN where the frame was rejected.
        reasons: (F,) one of ``REASONS`` per frame.
        n_blobs: (F,) number of components after masking and the noise filter.
        areas_px: (F,) pixel count of the single blob, 0 where rejected.
        static_mask: (H, W) bool, the masked pixels.
    """

    camera: str
    centroids_px: np.ndarray
    reasons: np.ndarray
    n_blobs: np.ndarray
    areas_px: np.ndarray
    static_mask: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.centroids_px.shape[0])

    def frames_with(self, reason: str) -> np.ndarray:
        """Indices of the frames with this reason."""
        return np.flatnonzero(self.reasons == reason)

    def counts(self) -> dict[str, int]:
        """{reason: number of frames}."""
        return {reason: int(np.sum(self.reasons == reason)) for reason in REASONS}


def grey(frame: np.ndarray) -> np.ndarray:
    """(H, W) grey image of an (H, W) or (H, W, 3) BGR frame (float64)."""
    frame = np.asarray(frame)
    if frame.ndim == 3 and frame.shape[2] == 3:
        frame = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.dtype == np.uint8 else frame.mean(axis=2)
    elif frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[:, :, 0]
    if frame.ndim != 2:
        raise InvalidConfig(f"a frame must be (H, W) or (H, W, 3), got shape {frame.shape}", field="frame")
    return frame.astype(np.float64, copy=False)


def static_mask(frames: Iterable[np.ndarray], config: BlobConfig = BlobConfig(),
                camera: str = "") -> np.ndarray:
    """Pixels bright in more than ``config.static_share`` of the frames, dilated.

    Args:
        frames: F frames (H, W) or (H, W, 3), all the same size; streamed once.
        config: threshold, share and dilation.
        camera: camera name for messages.

    Returns:
        (H, W) bool.

    Raises:
        CalibrationFailed: no frame, or frames of different sizes.
    """
    count: np.ndarray | None = None
    n_frames = 0
    for index, frame in enumerate(frames):
        image = grey(frame)
        if count is None:
            count = np.zeros(image.shape, dtype=np.int32)
        elif image.shape != count.shape:
            raise CalibrationFailed(f"camera {camera!r}: frame {index} is {image.shape[1]}x{image.shape[0]}, "
                                    f"frame 0 is {count.shape[1]}x{count.shape[0]}", camera=camera,
                                    frames=[index])
        count += image >= config.threshold
        n_frames += 1
    if count is None:
        raise CalibrationFailed(f"camera {camera!r}: the video has no frames", camera=camera, frames=[])
    mask = count > config.static_share * n_frames
    if config.mask_dilation_px > 0 and mask.any():
        size = 2 * config.mask_dilation_px + 1
        mask = cv2.dilate(mask.astype(np.uint8), np.ones((size, size), np.uint8)).astype(bool)
    return mask


def find_blob(frame: np.ndarray, mask: np.ndarray, config: BlobConfig = BlobConfig()
              ) -> tuple[np.ndarray, str, int, int]:
    """The single blob of one frame.

    Args:
        frame: (H, W) or (H, W, 3) frame.
        mask: (H, W) bool static mask (``static_mask``).
        config: detector parameters.

    Returns:
        ``(centroid_px (2,) or NaN, reason, n_blobs, area_px)``.
    """
    image = grey(frame)
    bright = (image >= config.threshold) & ~mask
    if not bright.any():
        return np.full(2, np.nan), NO_BLOB, 0, 0
    # Work on the bounding box of the bright pixels: components are the same, and a 2-MP frame stays cheap.
    rows = np.flatnonzero(bright.any(axis=1))
    cols = np.flatnonzero(bright.any(axis=0))
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    n_labels, labels, stats, _ = cv2.connectedComponentsWithStats(bright[r0:r1, c0:c1].astype(np.uint8),
                                                                  connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    kept = np.flatnonzero(areas >= config.min_area_px) + 1
    if kept.size == 0:
        return np.full(2, np.nan), NO_BLOB, 0, 0
    if kept.size > 1:
        return np.full(2, np.nan), SEVERAL_BLOBS, int(kept.size), 0
    label = kept[0]
    area = int(stats[label, cv2.CC_STAT_AREA])
    if area > config.max_area_px:
        return np.full(2, np.nan), BLOB_TOO_LARGE, 1, area
    ys, xs = np.nonzero(labels == label)
    weights = image[r0:r1, c0:c1][ys, xs] - config.threshold + 1.0
    centre = np.array([np.sum(weights * (xs + c0)), np.sum(weights * (ys + r0))]) / np.sum(weights)
    return centre, BLOB_FOUND, 1, area


def detect_blobs(frames: Iterable[np.ndarray], config: BlobConfig = BlobConfig(), *,
                 mask: np.ndarray | None = None, camera: str = "") -> BlobDetections:
    """The blob of every frame of one camera's video.

    Args:
        frames: F frames (H, W) or (H, W, 3). Without ``mask`` they are read twice (first for the static
            mask), so they must then be an array or a sequence; with a video stream, compute the mask with
            ``static_mask`` from a first pass and give it here.
        config: detector parameters.
        mask: (H, W) bool static mask; computed from ``frames`` when omitted.
        camera: camera name for messages and the result.

    Returns:
        ``BlobDetections`` (F frames).

    Raises:
        InvalidConfig: a one-shot iterator without ``mask``.
        CalibrationFailed: no frame, frames of different sizes or of another size than the mask.
    """
    if mask is None:
        if not isinstance(frames, np.ndarray | Sequence):
            raise InvalidConfig("detect_blobs reads the frames twice without a mask: pass an array or a "
                                "sequence, or compute the mask with static_mask first", field="mask")
        mask = static_mask(frames, config, camera)
    mask = np.asarray(mask, dtype=bool)
    centroids, reasons, counts, areas = [], [], [], []
    for index, frame in enumerate(frames):
        image = grey(frame)
        if image.shape != mask.shape:
            raise CalibrationFailed(f"camera {camera!r}: frame {index} is {image.shape[1]}x{image.shape[0]}, "
                                    f"the static mask {mask.shape[1]}x{mask.shape[0]}", camera=camera,
                                    frames=[index])
        centre, reason, count, area = find_blob(image, mask, config)
        centroids.append(centre)
        reasons.append(reason)
        counts.append(count)
        areas.append(area)
    if not centroids:
        raise CalibrationFailed(f"camera {camera!r}: the video has no frames", camera=camera, frames=[])
    return BlobDetections(camera=camera, centroids_px=np.array(centroids), reasons=np.array(reasons),
                          n_blobs=np.array(counts), areas_px=np.array(areas), static_mask=mask)
