"""Frame selections for calibration: fit / held-out splits, and frame lists that an error message can name."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.errors import InvalidConfig


def frame_ranges(frames: np.ndarray | Sequence[int]) -> list[tuple[int, int]]:
    """Runs of consecutive frame indices as inclusive ``(first, last)`` pairs.

    Args:
        frames: frame indices (any order, duplicates allowed) or an (F,) bool mask.

    Returns:
        Sorted, disjoint ranges; ``[]`` for no frame.
    """
    array = np.asarray(frames)
    indices = np.flatnonzero(array) if array.dtype == bool else np.unique(array.astype(np.int64))
    if indices.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(indices) > 1)
    starts = np.r_[indices[0], indices[breaks + 1]]
    ends = np.r_[indices[breaks], indices[-1]]
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def describe_frames(frames: np.ndarray | Sequence[int], limit: int = 6) -> str:
    """``"0-11, 40, 52-60 (+3 more runs)"``: the frames as runs, for error messages."""
    runs = frame_ranges(frames)
    if not runs:
        return "no frames"
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:limit])
    return text + (f" (+{len(runs) - limit} more runs)" if len(runs) > limit else "")


def ranges_mask(ranges: Sequence[Sequence[int]], n_frames: int) -> np.ndarray:
    """(F,) bool mask of inclusive ``(first, last)`` ranges (the inverse of ``frame_ranges``).

    Raises:
        InvalidConfig: a range outside ``0 … n_frames − 1`` or with first > last.
    """
    mask = np.zeros(int(n_frames), dtype=bool)
    for pair in ranges:
        first, last = (int(v) for v in pair)
        if not 0 <= first <= last < n_frames:
            raise InvalidConfig(f"frame range {first}-{last} is not within 0-{n_frames - 1}",
                                field="frames", first=first, last=last, n_frames=int(n_frames))
        mask[first:last + 1] = True
    return mask


def leading_split(n_frames: int, fit_fraction: float) -> np.ndarray:
    """Fit on the first ``fit_fraction`` of the frames, hold out the rest.

    Returns:
        (F,) bool, True for fit frames (the first ``round(fit_fraction · F)``).

    Raises:
        InvalidConfig: a fraction outside (0, 1].
    """
    if not 0 < fit_fraction <= 1:
        raise InvalidConfig(f"fit fraction must lie in (0, 1], got {fit_fraction}", field="fit_fraction")
    mask = np.zeros(int(n_frames), dtype=bool)
    mask[:int(round(fit_fraction * n_frames))] = True
    return mask


def interleaved_split(n_frames: int, block_frames: int) -> np.ndarray:
    """Alternate blocks of ``block_frames`` frames: even blocks fit, odd blocks held out.

    Blocks rather than single frames, because neighbouring frames of a slow wand are nearly the same sample:
    holding out every other frame would test on data the fit has all but seen.

    Returns:
        (F,) bool, True for fit frames.

    Raises:
        InvalidConfig: a block length below 1.
    """
    if int(block_frames) != block_frames or block_frames < 1:
        raise InvalidConfig(f"block length must be a positive number of frames, got {block_frames}",
                            field="block_frames")
    return (np.arange(int(n_frames)) // int(block_frames)) % 2 == 0


def central_frames(centroids_px: np.ndarray, image_sizes_px: Sequence[tuple[int, int]],
                   central_share: float = 0.6) -> np.ndarray:
    """(F,) bool: frames whose blob lies, in every camera that saw it, in the central part of the image —
    within ``central_share`` of the half-width and of the half-height from the image centre (a box of
    ``central_share`` × the image's sides); frames no camera saw are False. The spatial hold-out of the
    calibration benchmark fits on one side of this split and tests on the other.

    Args:
        centroids_px: (F, C, 2) blob centres, NaN where not seen.
        image_sizes_px: C (width, height).
        central_share: in (0, 1).
    """
    if not 0 < central_share < 1:
        raise InvalidConfig(f"central_share must lie in (0, 1), got {central_share}", field="central_share")
    centroids = np.asarray(centroids_px, dtype=np.float64)
    sizes = np.asarray(image_sizes_px, dtype=np.float64).reshape(1, -1, 2)
    seen = np.isfinite(centroids).all(axis=2)
    inside = (np.abs(centroids - (sizes - 1) / 2) <= central_share * sizes / 2).all(axis=2)
    return seen.any(axis=1) & np.where(seen, inside, True).all(axis=1)
