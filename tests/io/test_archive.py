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

from anatomocap.benchmarks.hostile_npz import write_detections_bomb, write_zeros_npz
from anatomocap.core.errors import CalibrationFailed, InvalidCheckpoint, InvalidDetections
from anatomocap.io._archive import ArchiveRefused, check_npz, check_zip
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


def test_a_deflated_bomb_is_refused_before_anything_is_decompressed(bomb):
    tracemalloc.start()
    try:
        with pytest.raises(InvalidDetections) as refused:
            read_detections(bomb)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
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
