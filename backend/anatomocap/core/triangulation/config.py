"""Parameters of strategic triangulation (paper §III-D; ALGORITHMS.md §3), with named presets.

A job stores ``config.to_dict()`` beside its results so that any result can be reproduced with
``StrategicConfig.from_dict(...)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from anatomocap.core.errors import InvalidConfig

#: Strategic triangulation enumerates every camera subset of a frame (2^C of them); the camera bitmask of a
#: result is stored in 16 bits inside the kernels.
MAX_STRATEGIC_CAMERAS = 16


def check_known_fields(cls: type, values: dict[str, Any], what: str, field: str) -> None:
    """Refuse ``values`` with keys that are not fields of the config dataclass ``cls``.

    Raises:
        InvalidConfig: ``unknown {what} parameters: [...]; known: [...]`` (``field`` and the unknown keys).
    """
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise InvalidConfig(f"unknown {what} parameters: {unknown}; known: {sorted(known)}", field=field,
                            unknown=unknown)


@dataclass(frozen=True)
class StrategicConfig:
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

    acceptance_limit_m: float = 0.10
    two_ray_multiplier: float = 1.5
    min_rays: int = 2
    chunk_frames: int = 250

    def __post_init__(self) -> None:
        for name in ("acceptance_limit_m", "two_ray_multiplier"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InvalidConfig(f"{name} must be a number, got {value!r}", field=name, value=repr(value))
            object.__setattr__(self, name, float(value))
        if not (math.isfinite(self.acceptance_limit_m) and self.acceptance_limit_m > 0):
            raise InvalidConfig(f"acceptance_limit_m must be finite and > 0 m, got {self.acceptance_limit_m}",
                                field="acceptance_limit_m", value=self.acceptance_limit_m)
        if not (math.isfinite(self.two_ray_multiplier) and self.two_ray_multiplier >= 1):
            raise InvalidConfig(f"two_ray_multiplier must be finite and >= 1, got {self.two_ray_multiplier}",
                                field="two_ray_multiplier", value=self.two_ray_multiplier)
        for name, low, high in (("min_rays", 2, MAX_STRATEGIC_CAMERAS), ("chunk_frames", 1, None)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise InvalidConfig(f"{name} must be an integer, got {value!r}", field=name,
                                    value=repr(value))
            if value < low or (high is not None and value > high):
                bounds = f"between {low} and {high}" if high is not None else f">= {low}"
                raise InvalidConfig(f"{name} must be {bounds}, got {value}", field=name, value=value)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable parameters, every field named."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> StrategicConfig:
        """Parameters stored by ``to_dict``; absent fields take their defaults.

        Raises:
            InvalidConfig: an unknown field, or a value outside its range.
        """
        check_known_fields(cls, values, "strategic triangulation", "strategic")
        return cls(**values)


PRESETS: dict[str, StrategicConfig] = {"paper": StrategicConfig()}
