"""Training parameters and their presets.

``paper`` is the schedule of the paper (§III-C): batch 8, lr 0.02 dropping ×0.1 at iterations 425,100,
850,100 and 3,050,100, only the keypoint head trainable before iteration 1,250,000, the end at 3,100,000,
lab:wild ≈ 80:20, input 1280×800. What the paper leaves to Detectron2's defaults is taken from them and named
so here: SGD with momentum 0.9, weight decay 1e-4, a linear warm-up over 1,000 iterations from 0.1 % of the
rate, 2,000 RPN proposals and 512 sampled boxes per image. The paper fine-tuned a pretrained Detectron2
person-keypoint model (its head-only phase only makes sense from such weights), so ``paper`` needs initial
weights; none are shipped or downloaded here.

``small`` trains every layer from the start on small images (short side 128 px, long side at most 160) with
AdamW, fewer proposals and sampled boxes: it lets a CPU run overfit a handful of images, which is what the
tests check. It is not a recipe for a useful model.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from anatomocap.core.errors import InvalidConfig

OPTIMIZERS = ("sgd", "adamw")


@dataclass(frozen=True)
class TrainingConfig:
    """Attributes:
        iterations: the run ends after this many (batches).
        batch_size: images per batch.
        base_lr: learning rate after warm-up, before the first step.
        lr_steps: iterations at which the rate is multiplied by ``lr_gamma``.
        lr_gamma: the factor of each step.
        head_only_until: before this iteration only the keypoint head (``roi_heads.keypoint_head`` and
            ``keypoint_predictor``) is trainable; all layers from then on.
        warmup_iterations, warmup_factor: the rate rises linearly from ``warmup_factor · base_lr``.
        optimizer: ``"sgd"`` (with ``momentum``) or ``"adamw"``.
        momentum, weight_decay: optimizer settings.
        grad_clip_norm: gradients are clipped to this norm (0: not clipped).
        lab_share: share of lab images in the batches (the rest is wild).
        min_size_px, max_size_px: torchvision's input scaling (short side, long-side cap).
        rpn_pre_nms_train, rpn_post_nms_train: RPN proposals kept before and after NMS, in training.
        box_batch_per_image: boxes sampled per image for the box head (a quarter are positives).
        checkpoint_every: iterations between checkpoints (the last iteration always writes one).
        log_every: iterations between loss records.
        seed: batches and weight initialisation come from it.
        needs_initial_weights: the schedule is a fine-tuning one (a head-only phase) and must start from
            pretrained weights.
    """

    iterations: int
    batch_size: int
    base_lr: float
    lr_steps: tuple[int, ...] = ()
    lr_gamma: float = 0.1
    head_only_until: int = 0
    warmup_iterations: int = 0
    warmup_factor: float = 0.001
    optimizer: str = "sgd"
    momentum: float = 0.9
    weight_decay: float = 1e-4
    grad_clip_norm: float = 0.0
    lab_share: float = 1.0
    min_size_px: int = 800
    max_size_px: int = 1280
    rpn_pre_nms_train: int = 2000
    rpn_post_nms_train: int = 2000
    box_batch_per_image: int = 512
    checkpoint_every: int = 5000
    log_every: int = 20
    seed: int = 0
    needs_initial_weights: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "lr_steps", tuple(int(s) for s in self.lr_steps))
        positive = ("iterations", "batch_size", "min_size_px", "max_size_px", "rpn_pre_nms_train",
                    "rpn_post_nms_train", "box_batch_per_image", "checkpoint_every", "log_every")
        for name in positive:
            if int(getattr(self, name)) < 1:
                raise InvalidConfig(f"training {name} must be >= 1, got {getattr(self, name)}", field=name)
        if not self.base_lr > 0 or not 0 < self.lr_gamma <= 1 or not 0 < self.warmup_factor <= 1:
            raise InvalidConfig(f"need base_lr > 0, 0 < lr_gamma <= 1, 0 < warmup_factor <= 1; got {self.base_lr}, "
                                f"{self.lr_gamma}, {self.warmup_factor}", field="base_lr")
        if list(self.lr_steps) != sorted(set(self.lr_steps)) or any(s < 1 for s in self.lr_steps):
            raise InvalidConfig(f"lr_steps must be increasing positive iterations, got {self.lr_steps}",
                                field="lr_steps")
        if self.optimizer not in OPTIMIZERS:
            raise InvalidConfig(f"unknown optimizer {self.optimizer!r}; known: {list(OPTIMIZERS)}", field="optimizer")
        if not 0 <= self.lab_share <= 1:
            raise InvalidConfig(f"lab_share must lie in [0, 1], got {self.lab_share}", field="lab_share")
        if self.min_size_px > self.max_size_px:
            raise InvalidConfig(f"min_size_px {self.min_size_px} exceeds max_size_px {self.max_size_px}",
                                field="min_size_px")
        for name in ("head_only_until", "warmup_iterations"):
            if getattr(self, name) < 0:
                raise InvalidConfig(f"{name} must be >= 0", field=name)
        if self.momentum < 0 or self.weight_decay < 0 or self.grad_clip_norm < 0:
            raise InvalidConfig("momentum, weight decay and gradient clipping must be >= 0", field="optimizer")

    def to_dict(self) -> dict[str, Any]:
        values = asdict(self)
        values["lr_steps"] = list(self.lr_steps)
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TrainingConfig:
        """Raises ``InvalidConfig`` on unknown keys."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InvalidConfig(f"unknown training parameters: {unknown}", field=unknown[0])
        return cls(**values)

    def with_overrides(self, **values: Any) -> TrainingConfig:
        """A copy with some values replaced (``None`` values are ignored)."""
        return replace(self, **{k: v for k, v in values.items() if v is not None})


PAPER = TrainingConfig(
    iterations=3_100_000, batch_size=8, base_lr=0.02, lr_steps=(425_100, 850_100, 3_050_100), lr_gamma=0.1,
    head_only_until=1_250_000, warmup_iterations=1000, warmup_factor=0.001, optimizer="sgd", momentum=0.9,
    weight_decay=1e-4, lab_share=0.8, min_size_px=800, max_size_px=1280, checkpoint_every=5000, log_every=20,
    needs_initial_weights=True,
)

SMALL = TrainingConfig(
    iterations=200, batch_size=2, base_lr=4e-4, lr_steps=(160,), lr_gamma=0.1, head_only_until=0,
    warmup_iterations=20, warmup_factor=0.1, optimizer="adamw", weight_decay=1e-4, grad_clip_norm=10.0,
    lab_share=1.0, min_size_px=128, max_size_px=160, rpn_pre_nms_train=300, rpn_post_nms_train=100,
    box_batch_per_image=4, checkpoint_every=100, log_every=1,
)

PRESETS: dict[str, TrainingConfig] = {"paper": PAPER, "small": SMALL}


def preset(name: str) -> TrainingConfig:
    """A named preset; ``InvalidConfig`` for an unknown name."""
    if name not in PRESETS:
        raise InvalidConfig(f"unknown training preset {name!r}; known: {sorted(PRESETS)}", field="preset")
    return PRESETS[name]
