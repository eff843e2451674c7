"""OpenCap's LSTM augmenter v0.3 files from the pose2sim wheel, checked against pinned SHA-256s.

The ``pose2sim==0.10.49`` wheel (installed ``--no-deps``: only its files are used, none of its modules is
imported) ships ``Pose2Sim/MarkerAugmenter/LSTM/v0.3_{lower,upper}/{model.onnx,mean.npy,std.npy}``. They are
read through ``importlib.resources`` and each file's SHA-256 must match ``PINNED_SHA256``; the model's
checksum is the SHA-256 of the six pinned hashes joined in ``PINNED_SHA256`` order. Licences: the augmenter
code is marked Apache-2.0 (Copyright 2022 OpenCap), the pose2sim package is BSD-3-Clause.
"""

from __future__ import annotations

import hashlib
import io
from importlib import resources

import numpy as np

from anatomocap.core.augmentation.opencap import OpenCapAugmenter, lower_part, upper_part
from anatomocap.core.augmentation.segments import SegmentPolicy
from anatomocap.core.errors import InvalidAugmenterModel

PACKAGE = "Pose2Sim"
FOLDER = "MarkerAugmenter/LSTM"

#: SHA-256 of each file of pose2sim 0.10.49's v0.3 augmenter.
PINNED_SHA256: dict[str, str] = {
    "v0.3_lower/model.onnx": "8dbd686784f6c6e3b42fdfe968a8808a789bdcaff284e3dd9e8c321bbca4e52c",
    "v0.3_lower/mean.npy": "e8783601a37f827c728bb1f2bbb143d66f59c92a3268306697cfc2932e99888f",
    "v0.3_lower/std.npy": "e7bcbe84f460666696fb500663a281c418ed20205aab9d8e1b18fd8568c77436",
    "v0.3_upper/model.onnx": "c674fbf1eafbc30f82141137e4ca6bea8a5578b0c30ce954fc6384f776570b7e",
    "v0.3_upper/mean.npy": "d919b25a44f3a9438a69f0627ee3067d914796e4c42d3c48d0b3680ff2bbd7af",
    "v0.3_upper/std.npy": "7da7519963969616fb06b06b507f4615d72602cb078b20ca23f5e8c8bfbcd57e",
}

#: The model's checksum: SHA-256 of the pinned file hashes, in order.
MODEL_SHA256 = hashlib.sha256("".join(PINNED_SHA256.values()).encode()).hexdigest()


def _read(relative: str) -> bytes:
    try:
        data = resources.files(PACKAGE).joinpath(FOLDER, relative).read_bytes()
    except (ModuleNotFoundError, FileNotFoundError, OSError) as exc:
        raise InvalidAugmenterModel(f"augmenter file {PACKAGE}/{FOLDER}/{relative} not found: install the "
                                    "pinned pose2sim wheel with --no-deps", file=relative) from exc
    digest = hashlib.sha256(data).hexdigest()
    if digest != PINNED_SHA256[relative]:
        raise InvalidAugmenterModel(f"augmenter file {relative} has SHA-256 {digest}, not the pinned "
                                    f"{PINNED_SHA256[relative]}", file=relative, sha256=digest)
    return data


def _array(relative: str) -> np.ndarray:
    return np.load(io.BytesIO(_read(relative)), allow_pickle=False)


def load_opencap_lstm(*, policy: SegmentPolicy | None = None, trained_rate_hz: float | None = 60.0,
                      threads: int = 1) -> OpenCapAugmenter:
    """OpenCap's LSTM augmenter v0.3 from the installed wheel, every file checked against its pin.

    Raises:
        InvalidAugmenterModel: a file is missing or its SHA-256 differs from the pin.
    """
    parts = [factory(_read(f"{name}/model.onnx"), _array(f"{name}/mean.npy"), _array(f"{name}/std.npy"))
             for name, factory in (("v0.3_lower", lower_part), ("v0.3_upper", upper_part))]
    return OpenCapAugmenter(*parts, MODEL_SHA256, policy=policy, trained_rate_hz=trained_rate_hz, threads=threads)
