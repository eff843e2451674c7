"""Archives are checked from their zip directory and ``.npy`` headers before anything is decompressed
(issue 16, finding 1): a deflated bomb, a header that lies about its shape, object arrays and non-zip
checkpoints are refused with the reader's typed error, and honest files still read."""

from __future__ import annotations

import io
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import numpy.lib.format as npy_format
import pytest
import torch

from anatomocap.benchmarks.hostile_npz import write_detections_bomb, write_directory_bomb, write_zeros_npz
from anatomocap.core.errors import CalibrationFailed, InvalidCheckpoint, InvalidDetections
from anatomocap.io._archive import (
    MAX_DIRECTORY_BYTES,
    ArchiveRefused,
    check_npz,
    check_zip,
    declared_directory_bytes,
)
from anatomocap.io.calibration_inputs import read_wand_npz
from anatomocap.io.detections_npz import read_detections
from anatomocap.io.keypoint_checkpoint import read_checkpoint_payload

#: The probe's file: 1 MB deflated, zeros of shape (8, 279620, 40, 3) float32, 1 GiB unpacked.
BOMB_SHAPE = (8, 279620, 40, 3)
BOMB_BYTES = 8 * 279620 * 40 * 3 * 4


@pytest.fixture(scope="module")
def bomb(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bomb") / "bomb.npz"
    size = write_detections_bomb(path, BOMB_SHAPE)
    assert size < 1_100_000
    with zipfile.ZipFile(path) as archive:
        assert archive.getinfo("keypoints.npy").file_size >= BOMB_BYTES
    return path


def test_the_bomb_builder_writes_an_honest_npz(tmp_path):
    path = tmp_path / "small.npz"
    write_zeros_npz(path, "keypoints", (2, 3000, 40, 3))
    with zipfile.ZipFile(path) as archive:
        assert archive.testzip() is None  # sizes and CRC are true
    with np.load(path) as data:
        assert data["keypoints"].shape == (2, 3000, 40, 3) and not data["keypoints"].any()
    write_detections_bomb(path, (2, 300, 40, 3))
    assert read_detections(path).keypoints.shape == (2, 300, 40, 3)  # a true detections file


def _refused_detections(path: Path) -> tuple[pytest.ExceptionInfo, int]:
    """``read_detections(path)``'s InvalidDetections and the peak of Python's allocations while refusing."""
    tracemalloc.start()
    try:
        with pytest.raises(InvalidDetections) as refused:
            read_detections(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return refused, peak


def test_a_deflated_bomb_is_refused_before_anything_is_decompressed(bomb):
    refused, peak = _refused_detections(bomb)
    assert refused.value.fields["unpacked_bytes"] >= BOMB_BYTES
    assert refused.value.fields["limit_bytes"] == 512 << 20
    assert "more than the limit" in refused.value.detail
    assert peak < 2 << 20, f"{peak} bytes allocated while refusing"
    with pytest.raises(CalibrationFailed, match="more than the limit"):
        read_wand_npz(bomb)


def _npz_with_member(name: str, payload: bytes) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(name, payload)
    return buffer.getvalue()


def _npy_header(shape, descr="<f4") -> bytes:
    out = io.BytesIO()
    npy_format.write_array_header_1_0(out, {"descr": descr, "fortran_order": False, "shape": shape})
    return out.getvalue()


def test_headers_that_lie_or_hold_objects_are_refused(tmp_path):
    lying = tmp_path / "lying.npz"
    lying.write_bytes(_npz_with_member("keypoints.npy", _npy_header((8, 10**9, 40, 3)) + bytes(64)))
    with pytest.raises(ArchiveRefused, match="declares shape") as refused:
        check_npz(lying, max_unpacked_bytes=1 << 30)
    assert refused.value.fields["shape"] == [8, 10**9, 40, 3]
    objects = tmp_path / "objects.npz"
    objects.write_bytes(_npz_with_member("keypoints.npy", _npy_header((1,), "|O") + bytes(8)))
    with pytest.raises(InvalidDetections, match="Python objects"):
        read_detections(objects)
    stray = tmp_path / "stray.npz"
    stray.write_bytes(_npz_with_member("notes.txt", b"hello"))
    with pytest.raises(ArchiveRefused, match="not an .npy array"):
        check_npz(stray, max_unpacked_bytes=1 << 20)


def test_honest_files_read_within_the_budget_and_not_beyond(tmp_path):
    path = tmp_path / "det.npz"
    np.savez_compressed(path, keypoints=np.zeros((2, 50, 3, 3), np.float32), camera_names=np.array(["a", "b"]),
                        keypoint_names=np.array(["x", "y", "z"]), frame_rate=np.float64(50))
    arrays = check_npz(path, max_unpacked_bytes=1 << 20)
    assert arrays["keypoints"].shape == (2, 50, 3, 3) and arrays["keypoints"].dtype == np.float32
    assert read_detections(path).keypoints.shape == (2, 50, 3, 3)
    with pytest.raises(InvalidDetections, match="more than the limit of 1000 bytes"):
        read_detections(path, max_unpacked_bytes=1000)


def test_checkpoints_must_be_torch_zips_within_the_budget(tmp_path):
    legacy = tmp_path / "legacy.pt"
    legacy.write_bytes(b"\x80\x02}q\x00." + bytes(100))  # a pickle, not torch's zip: the probe's IndexError
    with pytest.raises(InvalidCheckpoint, match="not a zip archive") as refused:
        read_checkpoint_payload(legacy)
    assert refused.value.fields["source"] == "legacy.pt"  # the file's name, never its folder
    big = tmp_path / "big.pt"
    torch.save({"format": "anatomocap.keypoint-rcnn", "model": torch.zeros(4096)}, big)
    with pytest.raises(InvalidCheckpoint, match="more than the limit"):
        read_checkpoint_payload(big, max_unpacked_bytes=4096)
    assert check_zip(big, max_unpacked_bytes=1 << 20)


def test_a_central_directory_of_many_entries_is_refused_before_zipfile_parses_it(tmp_path):
    """A 5 MB upload listing 100,000 entries: refused from the end record alone (``zipfile`` would have made
    100,000 objects first; 2 million took 13.6 s and 830 MB), for detections and checkpoints alike."""
    path = tmp_path / "many.npz"
    write_directory_bomb(path, 100_000)
    assert declared_directory_bytes(path) == 5_100_000 > MAX_DIRECTORY_BYTES
    refused, peak = _refused_detections(path)
    assert refused.value.fields == {"source": str(path), "directory_bytes": 5_100_000,
                                    "limit_bytes": MAX_DIRECTORY_BYTES}
    assert "central directory is 5100000 bytes" in refused.value.detail
    assert peak < 1 << 20, peak
    with pytest.raises(InvalidCheckpoint, match="central directory"):
        read_checkpoint_payload(path)


def test_the_directory_size_is_the_one_zipfile_reads(tmp_path):
    """The end record's directory size (zip64's where there is one) is the sum of the directory's entries as
    ``zipfile`` lists them, for numpy's, the bomb builder's zip64 and torch's archives."""
    np.savez(tmp_path / "plain.npz", a=np.zeros(3), b=np.ones((2, 2)))
    write_zeros_npz(tmp_path / "zip64.npz", "keypoints", (2, 300, 40, 3))
    torch.save({"weights": [torch.ones(2) for _ in range(300)]}, tmp_path / "checkpoint.pt")
    for name in ("plain.npz", "zip64.npz", "checkpoint.pt"):
        with zipfile.ZipFile(tmp_path / name) as archive:
            listed = sum(46 + len(m.orig_filename.encode()) + len(m.extra) + len(m.comment)
                         for m in archive.infolist())
        assert declared_directory_bytes(tmp_path / name) == listed, name
    (tmp_path / "short").write_bytes(b"PK\x05\x06")
    with pytest.raises(ArchiveRefused, match="no end of central directory"):
        declared_directory_bytes(tmp_path / "short")


def test_a_member_whose_local_header_is_broken_is_refused_with_the_typed_error(tmp_path):
    """The directory is sound but the member's own header is not (``zipfile`` raised BadZipFile, which
    escaped as an untyped error)."""
    path = tmp_path / "broken.npz"
    np.savez(path, keypoints=np.zeros((2, 3, 4, 3)))
    data = bytearray(path.read_bytes())
    data[:4] = b"XXXX"
    path.write_bytes(bytes(data))
    with pytest.raises(InvalidDetections, match="keypoints.npy' has no readable .npy header"):
        read_detections(path)
    with pytest.raises(CalibrationFailed):
        read_wand_npz(path)
