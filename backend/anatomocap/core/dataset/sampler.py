"""Batches mixing lab and wild images at a set ratio (paper §III-C: batch 8, lab:wild ≈ 80:20).

The paper consumed, per epoch, "a random mix of 1 round of the human-in-mocap-lab dataset and 24 rounds of the
human-in-the-wild dataset". Here each source is read in rounds: round r of a source is a permutation of its
images drawn from ``(seed, source, r)``; the batches take lab and wild images from the two streams so that,
after b batches, ``round(b · batch_size · lab_share)`` of the images came from the lab. Batch b is a pure
function of (seed, b), so a resumed training run gets the very batches it would have had.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anatomocap.core.errors import InvalidConfig, InvalidDataset

LAB, WILD = 0, 1


@dataclass(frozen=True)
class MixedSampler:
    """Attributes:
        n_lab: images in the lab source; n_wild: images in the wild source.
        batch_size: images per batch.
        lab_share: the lab's share of all images, in [0, 1].
        seed: the permutations' seed.

    Raises:
        InvalidConfig: a batch size < 1 or a share outside [0, 1].
        InvalidDataset: a share that needs a source that has no image.
    """

    n_lab: int
    n_wild: int
    batch_size: int
    lab_share: float
    seed: int = 0

    def __post_init__(self) -> None:
        if self.batch_size < 1 or not 0 <= self.lab_share <= 1:
            raise InvalidConfig(f"batch size must be >= 1 and lab share in [0, 1], got {self.batch_size}, "
                                f"{self.lab_share}", field="lab_share")
        if self.lab_share > 0 and self.n_lab == 0:
            raise InvalidDataset(f"a lab share of {self.lab_share:g} needs lab images, and there are none",
                                 lab_images=0)
        if self.lab_share < 1 and self.n_wild == 0:
            raise InvalidDataset(f"a lab share of {self.lab_share:g} needs wild images (COCO-WholeBody), and "
                                 f"there are none; give a wild set or a lab share of 1", wild_images=0)

    def _lab_before(self, batch: int) -> int:
        return int(np.floor(batch * self.batch_size * self.lab_share + 0.5))

    def _take(self, source: int, size: int, first: int, count: int) -> list[int]:
        out = []
        for position in range(first, first + count):
            round_, offset = divmod(position, size)
            order = np.random.default_rng([self.seed, source, round_]).permutation(size)
            out.append(int(order[offset]))
        return out

    def batch(self, index: int) -> list[tuple[int, int]]:
        """Batch ``index`` (0-based): ``batch_size`` pairs (source, image index), source ``LAB`` or ``WILD``."""
        lab_first, lab_next = self._lab_before(index), self._lab_before(index + 1)
        n_lab = lab_next - lab_first
        wild_first = index * self.batch_size - lab_first
        lab = self._take(LAB, self.n_lab, lab_first, n_lab) if n_lab else []
        wild = self._take(WILD, self.n_wild, wild_first, self.batch_size - n_lab) if self.batch_size > n_lab else []
        return [(LAB, i) for i in lab] + [(WILD, i) for i in wild]
