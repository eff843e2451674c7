"""The local file storage: names that cannot escape its root, atomic writes with SHA-256 and size, parts of
resumable uploads that keep their committed bytes."""

from __future__ import annotations

import hashlib
import os

import pytest

from anatomocap.services.storage import (
    ChecksumMismatch,
    LocalStorage,
    PartBusy,
    StorageError,
    check_key,
    new_key,
)


@pytest.fixture
def storage(tmp_path) -> LocalStorage:
    return LocalStorage(tmp_path / "root")


@pytest.mark.parametrize(
    "key",
    [
        "",
        "../x",
        "/etc/passwd",
        "a//b",
        "a/../b",
        "a/./b",
        "A/b",
        "a/B.npz",
        ".tmp/x",
        "a\\b",
        "a/b/",
        "a/ b",
        "a/b\x00",
        "x" * 513,
        "trials/1/../../etc",
    ],
)
def test_malformed_keys_are_refused(storage, key):
    with pytest.raises(StorageError):
        check_key(key)
    with pytest.raises(StorageError):
        storage.path(key)


def test_a_key_cannot_leave_the_root_through_a_link(storage, tmp_path):
    (tmp_path / "outside").mkdir()
    storage.root.mkdir(parents=True)
    os.symlink(tmp_path / "outside", storage.root / "trials")
    with pytest.raises(StorageError, match="outside the storage root"):
        storage.path("trials/1/x.npz")
    assert storage.path("uploads/1.part") == storage.root / "uploads" / "1.part"


def test_new_keys_are_random_and_suffixes_checked():
    first, second = new_key("trials/1/inputs", ".npz"), new_key("trials/1/inputs", ".npz")
    assert first != second and first.startswith("trials/1/inputs/") and first.endswith(".npz")
    for suffix in (".NPZ", "npz", "./x", ".toolongsuffix", "/.npz"):
        with pytest.raises(StorageError):
            new_key("trials/1", suffix)


def test_objects_appear_whole_on_commit_with_their_checksum(storage):
    data = os.urandom(3 << 20)
    key = new_key("trials/1/inputs", ".bin")
    pending = storage.create(key)
    for start in range(0, len(data), 1 << 20):
        pending.write(data[start : start + (1 << 20)])
    assert not storage.exists(key) and pending.local_path.read_bytes() == data
    stored = pending.commit()
    assert stored.size_bytes == len(data) and stored.sha256 == hashlib.sha256(data).hexdigest()
    assert storage.local_path(key).read_bytes() == data and list((storage.root / ".tmp").iterdir()) == []
    with pytest.raises(ValueError), storage.create(new_key("trials/1", ".bin")) as failing:
        failing.write(b"half")
        raise ValueError("the upload failed")
    assert list((storage.root / ".tmp").iterdir()) == []
    storage.delete(key)
    storage.delete(key)
    assert not storage.exists(key)
    with pytest.raises(FileNotFoundError):
        storage.local_path(key)


def test_scratch_files_move_in_and_the_scratch_folder_goes(storage):
    with storage.scratch() as folder:
        (folder / "markers.csv").write_text("frame,time_s\n")
        stored = storage.put_file("trials/2/triangulate/abc/markers.csv", folder / "markers.csv")
    assert not folder.exists()
    assert stored.sha256 == hashlib.sha256(b"frame,time_s\n").hexdigest() and stored.size_bytes == 13
    assert storage.open(stored.key).read() == b"frame,time_s\n"


def test_parts_keep_committed_chunks_and_drop_a_cut_one(storage):
    key = "uploads/abc.part"
    first = storage.open_part(key, 0)
    first.write(b"a" * 100)
    assert first.commit() == 100
    with pytest.raises(PartBusy):  # a committed chunk keeps the lock until its offset is recorded
        storage.open_part(key, 100)
    first.release()
    cut = storage.open_part(key, 100)
    cut.write(b"b" * 50)
    with pytest.raises(PartBusy):
        storage.open_part(key, 100)
    cut.abort()
    assert storage.part_size(key) == 100
    with pytest.raises(StorageError, match="fewer than the offset"):
        storage.open_part(key, 101)
    again = storage.open_part(key, 100)
    again.write(b"c" * 20)
    assert again.commit() == 120
    again.release()
    expected = b"a" * 100 + b"c" * 20
    with pytest.raises(ChecksumMismatch) as mismatch:
        storage.finish_part(key, "trials/1/videos/2/v.mp4", hashlib.sha256(b"other").hexdigest())
    assert mismatch.value.actual == hashlib.sha256(expected).hexdigest() and storage.part_size(key) == 120
    stored = storage.finish_part(key, "trials/1/videos/2/v.mp4", hashlib.sha256(expected).hexdigest())
    assert storage.local_path(stored.key).read_bytes() == expected and storage.part_size(key) == 0


def test_finding_7_scratch_folders_of_dead_processes_are_removed(tmp_path):
    """A scratch folder left by a killed process (issue #34, finding 7) is removed by the sweep's
    ``remove_stale_scratch``; one in use, in this process or another, is kept."""
    import multiprocessing
    import signal

    storage = LocalStorage(tmp_path / "storage")
    context = multiprocessing.get_context("fork")
    ready = context.Event()

    def hold_then_hang() -> None:
        with storage.scratch() as folder:
            (folder / "part").write_bytes(b"x")
            ready.set()
            signal.pause()

    child = context.Process(target=hold_then_hang)
    child.start()
    assert ready.wait(30)
    with storage.scratch() as mine:
        assert storage.remove_stale_scratch() == 0
        child.kill()
        child.join()
        assert storage.remove_stale_scratch() == 1
        assert [p for p in (tmp_path / "storage" / ".tmp").iterdir() if p.is_dir()] == [mine]
    assert list((tmp_path / "storage" / ".tmp").iterdir()) == []
