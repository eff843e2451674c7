"""Zip archives checked before anything in them is read: ``.npz`` files and torch checkpoints.

A deflated member can inflate a thousandfold (1 MB of zeros becomes 1 GiB), so readers never decompress a
member before its size is known to fit a budget. The zip's central directory declares each member's
uncompressed size, and Python's ``zipfile`` never yields more than that size (it stops there and checks the
CRC), so the sum of the declared sizes bounds what reading the archive can allocate. An ``.npy`` member's
header (shape and dtype, at most a few kB, read through ``numpy.lib.format``) must in addition describe no
more bytes than the member declares, and no object dtype (which would need pickle).

Sources: APPNOTE.TXT (PKWARE) §4.4.9 "uncompressed size"; NEP 1 / ``numpy.lib.format`` for the ``.npy`` header.
"""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.lib.format as npy_format

#: Budget of the decompressed bytes of one archive when the caller gives none (the service passes its
#: ``max_unpacked_bytes`` setting).
DEFAULT_MAX_UNPACKED_BYTES = 512 << 20
#: The same for a detector checkpoint (a ResNet-50 FPN Keypoint R-CNN is about 240 MB, with its optimizer
#: state about three times that).
DEFAULT_MAX_CHECKPOINT_BYTES = 2 << 30

_HEADER_READERS = {(1, 0): npy_format.read_array_header_1_0, (2, 0): npy_format.read_array_header_2_0}


class ArchiveRefused(ValueError):
    """An archive refused before it was read: not a zip, over the budget, or ``.npy`` headers that lie.

    Attributes:
        fields: structured facts for the reader's typed error (``unpacked_bytes``, ``limit_bytes``, ``member``).
    """

    def __init__(self, detail: str, **fields: object) -> None:
        super().__init__(detail)
        self.fields = fields


@dataclass(frozen=True)
class NpyMember:
    """One array of an ``.npz`` as its header declares it."""

    name: str
    shape: tuple[int, ...]
    dtype: np.dtype
    declared_bytes: int


def check_zip(path: str | os.PathLike, *, max_unpacked_bytes: int) -> list[zipfile.ZipInfo]:
    """The members of a zip whose declared uncompressed sizes sum to at most ``max_unpacked_bytes``.

    Raises:
        ArchiveRefused: not a zip file, or more declared bytes than the budget.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
    except (OSError, zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise ArchiveRefused(f"not a zip archive ({exc})") from exc
    unpacked = sum(member.file_size for member in members)
    if unpacked > max_unpacked_bytes:
        raise ArchiveRefused(f"the archive unpacks to {unpacked} bytes, more than the limit of "
                             f"{max_unpacked_bytes} bytes", unpacked_bytes=unpacked,
                             limit_bytes=max_unpacked_bytes)
    return members


def check_npz(path: str | os.PathLike, *, max_unpacked_bytes: int) -> dict[str, NpyMember]:
    """The arrays of an ``.npz`` (by key, without ``.npy``), checked from their headers alone.

    Raises:
        ArchiveRefused: see :func:`check_zip`; a member that is not an ``.npy`` array, an unreadable header,
            an object dtype, or a header describing more bytes than the member declares.
    """
    members = check_zip(path, max_unpacked_bytes=max_unpacked_bytes)
    arrays: dict[str, NpyMember] = {}
    with zipfile.ZipFile(path) as archive:
        for member in members:
            if member.is_dir():
                continue
            if not member.filename.endswith(".npy"):
                raise ArchiveRefused(f"member {member.filename!r} is not an .npy array", member=member.filename)
            with archive.open(member) as handle:
                try:
                    version = npy_format.read_magic(handle)
                    reader = _HEADER_READERS.get(version)
                    if reader is None:
                        raise ValueError(f"unsupported .npy format version {version}")
                    shape, _, dtype = reader(handle)
                except (ValueError, EOFError, OSError, SyntaxError, zipfile.BadZipFile) as exc:
                    raise ArchiveRefused(f"member {member.filename!r} has no readable .npy header ({exc})",
                                         member=member.filename) from exc
            if dtype.hasobject:
                raise ArchiveRefused(f"member {member.filename!r} holds Python objects, which are not read",
                                     member=member.filename, dtype=str(dtype))
            data_bytes = math.prod(shape) * dtype.itemsize
            if data_bytes > member.file_size:
                raise ArchiveRefused(f"member {member.filename!r} declares shape {list(shape)} of {dtype} "
                                     f"({data_bytes} bytes) in {member.file_size} bytes",
                                     member=member.filename, shape=list(shape), declared_bytes=member.file_size)
            key = member.filename[: -len(".npy")]
            arrays[key] = NpyMember(key, tuple(shape), dtype, member.file_size)
    return arrays
