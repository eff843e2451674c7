"""Zip archives checked before anything in them is read: ``.npz`` files and torch checkpoints.

A deflated member can inflate a thousandfold (1 MB of zeros becomes 1 GiB), so readers never decompress a
member before its size is known to fit a budget. The zip's central directory declares each member's
uncompressed size, and Python's ``zipfile`` never yields more than that size (it stops there and checks the
CRC), so the sum of the declared sizes bounds what reading the archive can allocate. An ``.npy`` member's
header (shape and dtype, at most a few kB, read through ``numpy.lib.format``) must in addition describe no
more bytes than the member declares, and no object dtype (which would need pickle).

Opening a zip, ``zipfile`` reads the whole central directory and makes a Python object of every entry in it,
so the directory's size, as the end record declares it, is bounded before ``zipfile`` opens the file: a
94 MB upload listing 2 million empty entries otherwise took 13.6 s and 830 MB to open (a 1 GiB one, the
detections limit, would need ≈ 9 GB).

Sources: APPNOTE.TXT (PKWARE) §4.4.9 "uncompressed size", §4.3.14–4.3.16 (zip64 end of central directory
record and locator, end of central directory record); NEP 1 / ``numpy.lib.format`` for the ``.npy`` header.
"""

from __future__ import annotations

import math
import os
import struct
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

#: Most central-directory bytes an archive may declare. An entry takes at least 46 bytes there; an .npz lists
#: a few (≈ 100 bytes), a torch checkpoint one per tensor (1,007 tensors: 56 kB; a Keypoint R-CNN with its
#: optimizer state has about a thousand).
MAX_DIRECTORY_BYTES = 4 << 20

#: End of central directory record (22 bytes and a comment of at most 65,535) and the zip64 locator (20 bytes)
#: and record (56 bytes, without extensible data) before it, as APPNOTE.TXT §4.3.14–4.3.16 lays them out.
_END_RECORD = struct.Struct("<4s4H2LH")
_ZIP64_LOCATOR = struct.Struct("<4sLQL")
_ZIP64_RECORD = struct.Struct("<4sQ2H2L4Q")
_MAX_COMMENT_BYTES = 0xFFFF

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


def declared_directory_bytes(path: str | os.PathLike) -> int:
    """The central directory's size in bytes as the zip's end records declare it, read the way ``zipfile``
    reads them: the last end-record signature within the file's final 65,557 bytes; where a zip64 locator
    and record precede it, the zip64 record's size (the end record then may hold 0xFFFFFFFF).

    Raises:
        ArchiveRefused: no end record (not a zip file).
    """
    with open(path, "rb") as handle:
        size = handle.seek(0, os.SEEK_END)
        tail_bytes = min(size, _END_RECORD.size + _MAX_COMMENT_BYTES)
        handle.seek(size - tail_bytes)
        tail = handle.read(tail_bytes)
        at = tail.rfind(b"PK\x05\x06")
        if at < 0 or at + _END_RECORD.size > len(tail):
            raise ArchiveRefused("not a zip archive (no end of central directory record)")
        directory_bytes = _END_RECORD.unpack_from(tail, at)[5]
        end = size - tail_bytes + at
        if end >= _ZIP64_LOCATOR.size + _ZIP64_RECORD.size:
            handle.seek(end - _ZIP64_LOCATOR.size - _ZIP64_RECORD.size)
            records = handle.read(_ZIP64_RECORD.size + _ZIP64_LOCATOR.size)
            if _ZIP64_LOCATOR.unpack_from(records, _ZIP64_RECORD.size)[0] == b"PK\x06\x07":
                record = _ZIP64_RECORD.unpack_from(records)
                if record[0] == b"PK\x06\x06":
                    directory_bytes = record[8]
    return directory_bytes


def check_zip(path: str | os.PathLike, *, max_unpacked_bytes: int) -> list[zipfile.ZipInfo]:
    """The members of a zip whose declared uncompressed sizes sum to at most ``max_unpacked_bytes``.

    Raises:
        ArchiveRefused: not a zip file, a central directory over ``MAX_DIRECTORY_BYTES`` (refused before
            ``zipfile`` parses it), or more declared bytes than the budget.
    """
    path = Path(path)
    try:
        directory_bytes = declared_directory_bytes(path)
    except OSError as exc:
        raise ArchiveRefused(f"not a zip archive ({exc})") from exc
    if directory_bytes > MAX_DIRECTORY_BYTES:
        raise ArchiveRefused(f"the archive's central directory is {directory_bytes} bytes, more than the limit "
                             f"of {MAX_DIRECTORY_BYTES} bytes (an archive of this kind lists a few entries)",
                             directory_bytes=directory_bytes, limit_bytes=MAX_DIRECTORY_BYTES)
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
            try:
                # opening a member reads its local header, which may disagree with the directory
                with archive.open(member) as handle:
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
