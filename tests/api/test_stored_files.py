"""``StoredFileResponse`` answers as Starlette's ``FileResponse`` does, checked against it: headers and body
of a small file (sent from memory) and of one over ``MEMORY_BYTES`` (streamed), a Range request, a
missing file."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from fastapi import FastAPI
from fastapi.responses import FileResponse

from anatomocap.api.stored_files import MEMORY_BYTES, StoredFileResponse

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient


def _client(path: Path) -> TestClient:
    app = FastAPI()

    @app.get("/starlette")
    def starlette_file() -> FileResponse:
        return FileResponse(path, media_type="application/json", filename="report.json",
                            content_disposition_type="inline")

    @app.get("/stored")
    def stored_file() -> FileResponse:
        return StoredFileResponse(path, media_type="application/json", filename="report.json",
                                  content_disposition_type="inline")

    return TestClient(app)


@pytest.mark.parametrize("size", [0, 48_213, MEMORY_BYTES, MEMORY_BYTES + 1, 3 * MEMORY_BYTES + 17])
def test_a_stored_file_answers_as_starlettes_file_response(tmp_path, size):
    path = tmp_path / "file.json"
    path.write_bytes(np.random.default_rng(size).integers(0, 256, size, dtype=np.uint8).tobytes())
    client = _client(path)
    for headers in ({}, {"Range": "bytes=10-99"}, {"Range": "bytes=0-4,20-29"}, {"Range": f"bytes={size + 5}-"}):
        expected, answered = client.get("/starlette", headers=headers), client.get("/stored", headers=headers)
        assert answered.status_code == expected.status_code
        if answered.status_code != 206 or "multipart" not in expected.headers["content-type"]:
            assert answered.headers.multi_items() == expected.headers.multi_items()
            assert answered.content == expected.content
    plain = client.get("/stored")
    assert plain.status_code == 200 and plain.content == path.read_bytes()
    assert plain.headers["content-length"] == str(size) and plain.headers["accept-ranges"] == "bytes"
    assert plain.headers["content-disposition"] == 'inline; filename="report.json"' and plain.headers["etag"]


def test_a_multipart_range_of_a_stored_file_is_answered(tmp_path):
    path = tmp_path / "file.json"
    path.write_bytes(bytes(range(256)) * 8)
    answered = _client(path).get("/stored", headers={"Range": "bytes=0-4,20-29"})
    assert answered.status_code == 206 and answered.headers["content-type"].startswith("multipart/byteranges")
    assert bytes(range(5)) in answered.content and bytes(range(20, 30)) in answered.content


def test_a_stored_file_that_storage_lost_is_an_error_of_the_route(tmp_path):
    with pytest.raises(FileNotFoundError):
        StoredFileResponse(tmp_path / "gone.json", media_type="application/json")
