"""Motion-JPEG in AVI (RIFF), written in parts so that a camera's segments are byte ranges of its video.

A video is ``head ‖ segment₀ ‖ segment₁ ‖ … ‖ index``: each segment is a run of ``00dc`` chunks (one JPEG
frame each), written while recording; the head (``RIFF``/``hdrl``/``movi`` headers, which hold the frame
count and sizes) and the ``idx1`` index are made at the end, from the chunk sizes. Every player and OpenCV
read the result as an ordinary AVI with its frame count and rate. AVI 1.0's 32-bit sizes limit a video to
``MAX_VIDEO_BYTES``.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

#: RIFF sizes are 32-bit; the agent stops recording before a camera's video passes this.
MAX_VIDEO_BYTES = (1 << 32) - (1 << 24)
_KEYFRAME = 0x10
_HAS_INDEX = 0x10


def frame_chunk(jpeg: bytes) -> bytes:
    """One frame as a ``00dc`` chunk (padded to an even length)."""
    pad = b"\0" if len(jpeg) % 2 else b""
    return b"00dc" + struct.pack("<I", len(jpeg)) + jpeg + pad


def _chunk(fourcc: bytes, payload: bytes) -> bytes:
    return fourcc + struct.pack("<I", len(payload)) + payload


def _list(kind: bytes, payload: bytes) -> bytes:
    return b"LIST" + struct.pack("<I", len(payload) + 4) + kind + payload


def chunk_size(jpeg_bytes: int) -> int:
    """Bytes ``frame_chunk`` makes of a JPEG of ``jpeg_bytes``."""
    return 8 + jpeg_bytes + jpeg_bytes % 2


def head(jpeg_sizes: Sequence[int], frame_rate: float, width_px: int, height_px: int) -> bytes:
    """The bytes before the first frame chunk of a video of JPEG frames of ``jpeg_sizes`` bytes, at
    ``frame_rate`` Hz, images ``width_px`` × ``height_px``."""
    n_frames = len(jpeg_sizes)
    movi_bytes = sum(chunk_size(n) for n in jpeg_sizes)
    largest = max(jpeg_sizes, default=0)
    scale, rate = 1000, int(round(frame_rate * 1000))
    avih = struct.pack("<IIIIIIIIII4I", int(round(1e6 / frame_rate)), int(largest * frame_rate), 0, _HAS_INDEX,
                       n_frames, 0, 1, largest, width_px, height_px, 0, 0, 0, 0)
    strh = struct.pack("<4s4sIHHIIIIIIIIhhhh", b"vids", b"MJPG", 0, 0, 0, 0, scale, rate, 0, n_frames, largest,
                       0xFFFFFFFF, 0, 0, 0, width_px, height_px)
    strf = struct.pack("<IiiHH4sIiiII", 40, width_px, height_px, 1, 24, b"MJPG", width_px * height_px * 3,
                       0, 0, 0, 0)
    hdrl = _list(b"hdrl", _chunk(b"avih", avih) + _list(b"strl", _chunk(b"strh", strh) + _chunk(b"strf", strf)))
    index_bytes = 8 + 16 * n_frames
    riff_size = 4 + len(hdrl) + 12 + movi_bytes + index_bytes
    return b"RIFF" + struct.pack("<I", riff_size) + b"AVI " + hdrl + b"LIST" + struct.pack("<I", movi_bytes + 4) \
        + b"movi"


def index(jpeg_sizes: Sequence[int]) -> bytes:
    """The ``idx1`` chunk after the frames: offsets relative to the ``movi`` fourcc."""
    entries, offset = [], 4
    for size in jpeg_sizes:
        entries.append(struct.pack("<4sIII", b"00dc", _KEYFRAME, offset, size))
        offset += chunk_size(size)
    return _chunk(b"idx1", b"".join(entries))


def video_size(jpeg_sizes: Sequence[int], frame_rate: float, width_px: int, height_px: int) -> int:
    """Bytes of the whole video of these frames."""
    return (len(head(jpeg_sizes, frame_rate, width_px, height_px)) + sum(chunk_size(n) for n in jpeg_sizes)
            + 8 + 16 * len(jpeg_sizes))


def read_frames(data: bytes) -> list[bytes]:
    """The JPEG frames of an AVI written here, in order, from its ``idx1`` index (for checks)."""
    movi = data.index(b"movi")
    idx = data.rindex(b"idx1")
    (size,) = struct.unpack_from("<I", data, idx + 4)
    frames = []
    for entry in range(size // 16):
        _, _, offset, length = struct.unpack_from("<4sIII", data, idx + 8 + 16 * entry)
        start = movi + offset + 8
        frames.append(data[start:start + length])
    return frames
