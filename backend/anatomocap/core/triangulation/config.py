"""Parameters of strategic triangulation (paper §III-D; ALGORITHMS.md §3), with named presets.

A job stores ``config.to_dict()`` beside its results so that any result can be reproduced with
``StrategicConfig.from_dict(...)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from anatomocap.core.config import CheckedConfig, integer, number

#: Strategic triangulation enumerates every camera subset of a frame (2^C of them); the camera bitmask of a
#: result is stored in 16 bits inside the kernels.
MAX_STRATEGIC_CAMERAS = 16


@dataclass(frozen=True)
class StrategicConfig(CheckedConfig, what="strategic triangulation", key="strategic"):
    """Strategic triangulation parameters.

    Attributes:
        acceptance_limit_m: a candidate whose maxRayDistance exceeds this is dropped, metres (paper: rays
            within 10 cm of the point are "easy to accept"). Must be finite and > 0.
        two_ray_multiplier: m_f of the temporal cost Σ_f (m_f d_f)² when either chosen point of a frame pair
            has exactly two rays (paper: 1.5). Must be finite and ≥ 1; 1 disables the penalty.
        min_rays: smallest camera combination considered (paper: 2). From 2 to ``MAX_STRATEGIC_CAMERAS``.
            The "weighted" all-cameras method uses it too: fewer rays than this give no estimate.
        chunk_frames: frames processed between two progress reports and between two write-outs of the
            frames whose choice is settled; the memory held per marker scales with it. The result does not
            depend on it. Must be ≥ 1.

    Raises:
        InvalidConfig: a value outside its range, naming the field.
    """

    acceptance_limit_m: float = number(0.10, above=0)
    two_ray_multiplier: float = number(1.5, at_least=1)
    min_rays: int = integer(2, at_least=2, at_most=MAX_STRATEGIC_CAMERAS)
    chunk_frames: int = integer(250, at_least=1)


PRESETS: dict[str, StrategicConfig] = {"paper": StrategicConfig()}
