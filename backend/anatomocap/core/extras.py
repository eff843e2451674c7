"""The optional parts of the install (pyproject extras) and the check a feature that needs one makes first.

The default install (MediaPipe, OpenCap's ONNX augmenter, OpenSim) has no PyTorch: on x86_64 its builds bring
5.3 GB of CUDA libraries. The ``torch`` extra adds it for what needs it: the anatomical detector (torchvision's
Keypoint R-CNN), registering or training a detector or augmenter model, and the lab's own augmenter. Those
features call :func:`require_torch` before importing anything that imports torch, so that an install without
it answers with :class:`ExtraNotInstalled` naming the feature and the extra, not ``ModuleNotFoundError``.
"""

from __future__ import annotations

import importlib.util

from anatomocap.core.errors import ExtraNotInstalled

#: The extra and the packages it provides.
TORCH_EXTRA = "torch"
TORCH_PACKAGES = ("torch", "torchvision")


def require_torch(purpose: str) -> None:
    """Return if PyTorch and torchvision can be imported; nothing is imported here.

    Args:
        purpose: what needs them, as a sentence's subject ("the anatomical detector").

    Raises:
        ExtraNotInstalled: either package is missing; ``extra`` is ``torch``, ``missing`` the package names.
    """
    missing = [name for name in TORCH_PACKAGES if importlib.util.find_spec(name) is None]
    if missing:
        raise ExtraNotInstalled(
            f"{purpose} needs PyTorch, which this installation does not have: install the '{TORCH_EXTRA}' extra "
            f"(pip install -e '.[{TORCH_EXTRA}]'; the README's \"Installing\")", extra=TORCH_EXTRA, missing=missing)
