"""Strategic triangulation (paper §III-D; ALGORITHMS.md §3) and plain all-camera weighted triangulation.

Both take the rays of a whole trial — ``centers_world`` (C, 3) camera centres in metres, ``directions_world``
(C, F, K, 3) unit ray directions (NaN where camera c did not detect marker k in frame f) and ``weights``
(C, F, K) the detector's confidences (0 or NaN ignores a ray) — and return a ``TriangulationResult``.

Strategic triangulation, one marker at a time: every combination of ≥ ``min_rays`` cameras that saw the
marker in a frame is triangulated with eq. 2; combinations whose maxRayDistance exceeds the acceptance limit
are dropped, then those beaten by a combination with more rays (smaller maxRayDistance); in each maximal run
of consecutive frames with survivors a Viterbi pass picks one survivor per frame minimising Σ_f (m_f d_f)²,
m_f = ``two_ray_multiplier`` when either chosen point has exactly two rays, else 1. Ties go to the candidate
with more rays, then the lower camera bitmask (a one-frame run therefore keeps its largest combination).

Threads: the markers are independent, so ``triangulate_strategic`` splits them into blocks run side by side
by threads (the kernels release the GIL), by default one per core this process may use
(``core.cores.usable_cores``); the result does not depend on their number.

Memory: frames are processed in chunks of ``config.chunk_frames``. For each marker only the survivors of the
open run that are not yet settled are kept, as a 16-bit camera bitmask and a 16-bit back-pointer each; at
each chunk's end the frames where the best paths to every current survivor have merged are final, are
written (re-triangulating the chosen combination) and leave the store. The store therefore holds about a
chunk of frames per marker, whatever the trial's length (in the worst case, paths that never merge, it holds
the whole run at 4 bytes per survivor), plus an 8-byte store offset per frame and marker. The result does not
depend on the chunk size.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import ModuleType, SimpleNamespace

import numpy as np

from anatomocap.core.cores import usable_cores
from anatomocap.core.errors import InvalidCalibration, InvalidConfig
from anatomocap.core.triangulation import aot
from anatomocap.core.triangulation.config import MAX_STRATEGIC_CAMERAS, StrategicConfig

#: The camera bitmask of a result is a uint32.
MAX_CAMERAS = 32

Progress = Callable[[int, int], None]

#: The compiled kernels (``aot.load()``: the ahead-of-time build when current, else numba's JIT), loaded by
#: the first triangulation so that importing this module loads no compiler.
_kernels: ModuleType | SimpleNamespace | None = None


def compiled_kernels() -> ModuleType | SimpleNamespace:
    """The kernels of ``aot.EXPORTS``, loaded once per process."""
    global _kernels
    if _kernels is None:
        _kernels = aot.load()
    return _kernels


def check_threads(threads: object) -> int:
    """``threads`` when it is an int ≥ 1.

    Raises:
        InvalidConfig: anything else.
    """
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InvalidConfig(f"threads must be an integer >= 1, got {threads!r}", field="threads",
                            value=repr(threads))
    return threads


def subset_tables(n_cameras: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Subset bookkeeping for up to ``n_cameras`` used rays.

    Returns:
        ``(order, order_start, lowest, popcount, binomial)``: for n used rays, ``order[order_start[n]:
        order_start[n + 1]]`` lists the bitmasks over those n rays with at least two rays, sorted by ray count
        (descending) then bitmask; ``lowest`` (2^C,) is the index of each mask's lowest set bit; ``popcount``
        (2^C,) its number of set bits; ``binomial`` (C + 1, C + 1) the number of masks of n rays with r set
        (``binomial[n, r]``), the length of each ray count's block.
    """
    size = 1 << n_cameras
    masks = np.arange(size, dtype=np.int64)
    popcount = np.zeros(size, dtype=np.int64)
    for bit in range(n_cameras):
        popcount += (masks >> bit) & 1
    lowest = np.zeros(size, dtype=np.int64)
    lowest[1:] = np.log2(masks[1:] & -masks[1:]).astype(np.int64)
    parts = []
    for n in range(n_cameras + 1):
        sub = masks[: 1 << n]
        sub = sub[popcount[: 1 << n] >= 2]
        parts.append(sub[np.lexsort((sub, -popcount[sub]))])
    order_start = np.zeros(n_cameras + 2, dtype=np.int64)
    order_start[1:] = np.cumsum([len(p) for p in parts])
    binomial = np.array([[math.comb(n, r) for r in range(n_cameras + 1)] for n in range(n_cameras + 1)],
                        dtype=np.int64)
    return np.concatenate(parts).astype(np.int64), order_start, lowest, popcount, binomial


@dataclass(frozen=True, eq=False)
class TriangulationResult:
    """3D estimates of K markers over F frames.

    Attributes:
        points_world: (F, K, 3) metres; NaN where there is no estimate.
        camera_mask: (F, K) uint32 bitmask of the cameras used (bit c = camera c); 0 where no estimate.
        ray_count: (F, K) int32 number of cameras used; 0 where no estimate.
        max_ray_distance_m: (F, K) largest perpendicular distance from the point to a used ray, metres; NaN
            where no estimate.
        method: ``"strategic"``, ``"weighted"`` (all cameras), ``"temporal"`` or ``"reference-strategic"``.
        filled: (F, K) bool, True where a point bridges a short gap without rays (the temporal model's gap
            filling: ray count 0, no cameras); None for methods that never fill.
    """

    points_world: np.ndarray
    camera_mask: np.ndarray
    ray_count: np.ndarray
    max_ray_distance_m: np.ndarray
    method: str
    filled: np.ndarray | None = None

    @classmethod
    def empty(cls, n_frames: int, n_markers: int, method: str) -> TriangulationResult:
        """A result with no estimate anywhere, to be filled in."""
        return cls(np.full((n_frames, n_markers, 3), np.nan), np.zeros((n_frames, n_markers), np.uint32),
                   np.zeros((n_frames, n_markers), np.int32), np.full((n_frames, n_markers), np.nan), method)

    def cameras_used(self, frame: int, marker: int) -> tuple[int, ...]:
        """Indices of the cameras used for one estimate (empty where none)."""
        mask = int(self.camera_mask[frame, marker])
        return tuple(c for c in range(MAX_CAMERAS) if (mask >> c) & 1)


def check_rays(centers_world: np.ndarray, directions_world: np.ndarray, weights: np.ndarray,
               max_cameras: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate trial rays and return them as C-contiguous float64 arrays.

    Raises:
        ValueError: shapes that disagree, non-finite camera centres, negative or infinite weights.
        InvalidCalibration: more than ``max_cameras`` cameras.
    """
    centers = np.ascontiguousarray(centers_world, dtype=np.float64)
    directions = np.ascontiguousarray(directions_world, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    if centers.ndim != 2 or centers.shape[1] != 3:
        raise ValueError(f"centers_world must be (C, 3), got {centers.shape}")
    n_cameras = centers.shape[0]
    if directions.ndim != 4 or directions.shape[0] != n_cameras or directions.shape[3] != 3:
        raise ValueError(f"directions_world must be ({n_cameras}, F, K, 3), got {directions.shape}")
    if weights.shape != directions.shape[:3]:
        raise ValueError(f"weights must be {directions.shape[:3]} (C, F, K), got {weights.shape}")
    if not np.isfinite(centers).all():
        raise ValueError("camera centres must be finite")
    if np.isinf(weights).any() or (weights < 0).any():
        raise ValueError("ray weights must be finite and >= 0 (NaN or 0 ignores a ray)")
    if n_cameras > max_cameras:
        raise InvalidCalibration(
            f"{n_cameras} cameras: this triangulation handles at most {max_cameras}",
            cameras=n_cameras, max_cameras=max_cameras)
    return centers, directions, weights


class _RunStore:
    """One marker's Viterbi state between chunks and the unwritten survivors of its open run."""

    def __init__(self, n_frames: int, n_candidates: int, capacity: int) -> None:
        self.arrays = (np.empty((3, n_candidates)), np.empty(n_candidates), np.empty(n_candidates),
                       np.array([0, -1, 0], dtype=np.int64), np.empty(capacity, dtype=np.uint16),
                       np.empty(capacity, dtype=np.uint16), np.empty(n_frames, dtype=np.int64))

    @property
    def fill(self) -> int:
        return int(self.arrays[3][2])

    def grow(self, needed: int) -> None:
        pointer, mask = self.arrays[4:6]
        size = max(2 * pointer.shape[0], needed)
        grown = []
        for old in (pointer, mask):
            new = np.empty(size, dtype=old.dtype)
            new[: self.fill] = old[: self.fill]
            grown.append(new)
        self.arrays = self.arrays[:4] + tuple(grown) + self.arrays[6:]


def _scratch(n_cameras: int, n_candidates: int) -> tuple[np.ndarray, ...]:
    """Work arrays of ``strategic_kernel``, shared by the markers one thread triangulates, in the kernel's order:
    per used ray its eq. 2 terms (C, 9) and (C, U) (C, 6); per subset its sums (9, 2^C) and pair bound (2^C,);
    a 9-sum accumulator; the used rays' camera indices; the frame's survivors: points (3, S), costs, m²
    factors, camera masks, back-pointers; path tracing: two node lists and marks; one ray count's subsets
    listed for solving, their points (3, S), largest squared ray distances and sums (9, S); per subset the
    largest pair bound of one ray with its rays (2^C,). S = number of subsets with at least two cameras."""
    return (np.empty((n_cameras, 9)), np.empty((n_cameras, 6)), np.empty((9, 1 << n_cameras)),
            np.empty(1 << n_cameras), np.empty(9), np.empty(n_cameras, dtype=np.int64),
            np.empty((3, n_candidates)), np.empty(n_candidates), np.empty(n_candidates),
            np.empty(n_candidates, dtype=np.int64), np.empty(n_candidates, dtype=np.int64),
            np.empty(n_candidates, dtype=np.int64), np.empty(n_candidates, dtype=np.int64),
            np.zeros(n_candidates, dtype=np.bool_), np.empty(n_candidates, dtype=np.int64),
            np.empty((3, n_candidates)), np.empty(n_candidates), np.empty((9, n_candidates)),
            np.empty(1 << n_cameras))


def triangulate_strategic(centers_world: np.ndarray, directions_world: np.ndarray, weights: np.ndarray,
                          config: StrategicConfig | None = None,
                          progress: Progress | None = None, threads: int | None = None) -> TriangulationResult:
    """Strategic triangulation of every marker of a trial (paper §III-D), compiled.

    Args:
        centers_world: (C, 3) camera centres, metres; C ≤ 16.
        directions_world: (C, F, K, 3) unit ray directions; NaN where not detected.
        weights: (C, F, K) confidences ≥ 0; 0 or NaN ignores the ray.
        config: parameters (default: the ``paper`` preset).
        progress: called as ``progress(done_frames, total_frames)`` after each chunk of frames.
        threads: markers triangulated side by side, in blocks of consecutive markers (default:
            ``usable_cores()``, one per core this process may use); at most one per marker. The
            result is the same bit for bit whatever the number.

    Returns:
        ``TriangulationResult`` with ``method="strategic"``. No estimate (NaN) where a frame has no surviving
        combination: fewer than ``min_rays`` cameras, only singular (near-parallel) combinations, or none
        within the acceptance limit.

    Raises:
        ValueError: inconsistent shapes, non-finite centres, negative or infinite weights.
        InvalidCalibration: more than 16 cameras (2^C combinations per frame).
        InvalidConfig: ``threads`` not an integer ≥ 1.
    """
    config = StrategicConfig() if config is None else config
    threads = usable_cores() if threads is None else check_threads(threads)
    centers, directions, weights = check_rays(centers_world, directions_world, weights, MAX_STRATEGIC_CAMERAS)
    n_cameras, n_frames, n_markers, _ = directions.shape
    result = TriangulationResult.empty(n_frames, n_markers, "strategic")
    out = (result.points_world, result.camera_mask, result.ray_count, result.max_ray_distance_m)
    kernels = compiled_kernels()
    tables = subset_tables(n_cameras)
    n_candidates = max(1, (1 << n_cameras) - n_cameras - 1)
    chunk = config.chunk_frames
    stores = [_RunStore(n_frames, n_candidates, 4 * min(n_frames, chunk) + n_candidates)
              for _ in range(n_markers)]
    blocks = np.array_split(np.arange(n_markers), min(threads, n_markers)) if n_markers else []
    scratches = [_scratch(n_cameras, n_candidates) for _ in blocks]
    limit2 = config.acceptance_limit_m ** 2
    multiplier2 = config.two_ray_multiplier ** 2

    def run_block(markers: np.ndarray, scratch: tuple[np.ndarray, ...], f_start: int, f_stop: int) -> None:
        for k in markers:
            store = stores[k]
            f = f_start
            while f < f_stop:
                f = kernels.strategic_kernel(centers, directions, weights, int(k), f, f_stop, limit2,
                                             multiplier2, config.min_rays, tables, scratch, store.arrays, out)
                if f < f_stop:
                    store.grow(store.fill + n_candidates)

    pool = None
    if len(blocks) > 1:
        pool = ThreadPoolExecutor(len(blocks), thread_name_prefix="anatomocap-triangulation")
    try:
        for f_start in range(0, n_frames, chunk):
            f_stop = min(n_frames, f_start + chunk)
            if pool is None:
                for block, scratch in zip(blocks, scratches, strict=True):
                    run_block(block, scratch, f_start, f_stop)
            else:
                for done in [pool.submit(run_block, block, scratch, f_start, f_stop)
                             for block, scratch in zip(blocks, scratches, strict=True)]:
                    done.result()
            if progress is not None:
                progress(f_stop, n_frames)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return result


def triangulate_all_cameras(centers_world: np.ndarray, directions_world: np.ndarray, weights: np.ndarray,
                            config: StrategicConfig | None = None,
                            progress: Progress | None = None) -> TriangulationResult:
    """Weighted triangulation (eq. 2) of all cameras that saw each marker: the "weighted" method.

    Same arguments as ``triangulate_strategic``; of the config only ``min_rays`` (fewer rays give no
    estimate) and ``chunk_frames`` apply. The acceptance limit is deliberately NOT applied: this method is the
    plain baseline the paper's strategy is compared with, so its estimates are reported as they are, with
    their ``max_ray_distance_m`` for the caller to judge.

    Returns:
        ``TriangulationResult`` with ``method="weighted"``; NaN where fewer than ``min_rays`` cameras saw the
        marker or the system is singular.

    Raises:
        ValueError: inconsistent shapes, non-finite centres, negative or infinite weights.
        InvalidCalibration: more than 32 cameras.
    """
    config = StrategicConfig() if config is None else config
    centers, directions, weights = check_rays(centers_world, directions_world, weights, MAX_CAMERAS)
    n_frames, n_markers = directions.shape[1:3]
    result = TriangulationResult.empty(n_frames, n_markers, "weighted")
    kernels = compiled_kernels()
    for f_start in range(0, n_frames, config.chunk_frames):
        f_stop = min(n_frames, f_start + config.chunk_frames)
        kernels.all_cameras_kernel(centers, directions, weights, f_start, f_stop, config.min_rays,
                                   result.points_world, result.camera_mask, result.ray_count,
                                   result.max_ray_distance_m)
        if progress is not None:
            progress(f_stop, n_frames)
    return result
