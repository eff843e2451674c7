"""File storage of the service: uploads and results, behind a small interface (``Storage``) so that an
object store can replace the local folder later.

Names (keys) are made by the service, never taken from a client: ``/``-separated segments of lower-case
letters, digits, ``_``, ``-`` and (after the first character) ``.``, checked by :func:`check_key`, and the
local store resolves every key inside its root (no ``..``, no absolute paths, no symbolic link out).

Every write is atomic: bytes go to a temporary file under ``<root>/.tmp`` (same file system), are flushed to
disk, and are renamed into place only when complete; an abandoned write leaves no object. Hashing (SHA-256)
and size counting happen while the bytes stream through, in constant memory.

Resumable uploads keep a *part* object that grows chunk by chunk (:meth:`Storage.open_part`): a chunk is
written after the committed length and either committed (flushed) or cut off again, so a client that drops
mid-chunk loses that chunk only. An exclusive lock on the part refuses a second writer at the same time.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import os
import re
import shutil
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Protocol

from anatomocap.io._files import file_sha256
from anatomocap.services.scratch import held_scratch, remove_stale_scratch

_SEGMENT = r"[a-z0-9][a-z0-9_.\-]*"
KEY_PATTERN = re.compile(rf"^{_SEGMENT}(/{_SEGMENT})*$")
_SUFFIX = re.compile(r"^(\.[a-z0-9]{1,8})?$")
_MAX_KEY = 512


class StorageError(Exception):
    """A key that is not the service's, or a storage operation that cannot be done."""


class PartBusy(StorageError):
    """Another writer holds the part (a second chunk of the same upload arrived concurrently)."""


class ChecksumMismatch(StorageError):
    """The bytes do not have the SHA-256 they were declared with (``actual`` is theirs)."""

    def __init__(self, key: str, expected: str, actual: str) -> None:
        super().__init__(f"{key!r}: SHA-256 {actual}, expected {expected}")
        self.expected = expected
        self.actual = actual


def check_key(key: str) -> str:
    """``key`` if it is a well-formed storage key (see the module docstring), else ``StorageError``."""
    if len(key) > _MAX_KEY or not KEY_PATTERN.fullmatch(key) or any(s in (".", "..") for s in key.split("/")):
        raise StorageError(f"not a storage key: {key!r}")
    return key


def new_key(prefix: str, suffix: str = "") -> str:
    """A fresh key ``<prefix>/<random hex><suffix>``; ``suffix`` is empty or ``.ext`` (1-8 of a-z 0-9)."""
    if not _SUFFIX.fullmatch(suffix):
        raise StorageError(f"not a file suffix: {suffix!r}")
    return check_key(f"{prefix}/{uuid.uuid4().hex}{suffix}")


@dataclass(frozen=True)
class StoredObject:
    """An object in storage: its key, size and SHA-256 (hex)."""

    key: str
    size_bytes: int
    sha256: str


class PendingObject(Protocol):
    """A new object being written; nothing is visible under ``key`` before :meth:`commit`."""

    key: str
    size_bytes: int

    @property
    def local_path(self) -> Path:
        """The bytes written so far, as a local file (for readers that validate before committing)."""

    def write(self, data: bytes) -> None: ...

    def commit(self) -> StoredObject:
        """Make the object visible under ``key`` (replacing any object there)."""

    def abort(self) -> None:
        """Discard what was written (no effect after ``commit``)."""

    def __enter__(self) -> PendingObject: ...

    def __exit__(self, *exc_info: object) -> None:
        """Abort unless committed."""


class PartWriter(Protocol):
    """One chunk being appended to a part at ``offset``, holding the part's lock until :meth:`release`.

    Nothing in the part changes before the first :meth:`write` (which drops any bytes beyond ``offset``),
    so a writer that finds, under the lock, that ``offset`` is no longer the committed one can be released
    without touching the part.
    """

    offset: int
    size_bytes: int

    def write(self, data: bytes) -> None: ...

    def commit(self) -> int:
        """Flush the chunk to disk; returns the part's new length. The lock is kept (see :meth:`release`)."""

    def abort(self) -> None:
        """Cut the part back to ``offset`` if anything was written (the committed bytes are kept); release."""

    def release(self) -> None:
        """Let other writers in (idempotent)."""


class Storage(Protocol):
    """What the service needs from a file store."""

    def create(self, key: str) -> PendingObject:
        """Start writing a new object under ``key`` (use as a context manager: aborted on error)."""

    def put_file(self, key: str, path: Path) -> StoredObject:
        """Move a finished local file (written in :meth:`scratch`) into the store under ``key``."""

    def scratch(self) -> contextlib.AbstractContextManager[Path]:
        """A temporary local folder for writers of several files; removed afterwards."""

    def remove_stale_scratch(self) -> int:
        """Remove the scratch folders that no live process holds (left by killed workers); their count."""

    def work_folder(self, key: str) -> Path:
        """A local folder for a stage's intermediate files that outlives one attempt (a retried stage finds
        what the last attempt finished); created if needed."""

    def remove_work_folder(self, key: str) -> None:
        """Remove a work folder and its files; a missing one is not an error."""

    def open(self, key: str) -> BinaryIO: ...

    def local_path(self, key: str) -> Path:
        """A local file with the object's bytes (for the pipeline's readers, which take paths)."""

    def exists(self, key: str) -> bool: ...

    def delete(self, key: str) -> None:
        """Remove the object; a missing object is not an error."""

    def open_part(self, key: str, offset: int) -> PartWriter:
        """Append a chunk to the part ``key`` at ``offset`` (bytes beyond it, from a chunk that was cut
        off, are dropped). Raises ``PartBusy`` if another chunk is being written."""

    def part_size(self, key: str) -> int:
        """Bytes in the part (0 if it does not exist yet)."""

    def finish_part(self, key: str, target: str, expected_sha256: str | None = None) -> StoredObject:
        """Hash the complete part and move it to ``target``; raises ``ChecksumMismatch`` (the part stays)
        if its SHA-256 is not ``expected_sha256``."""


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _hash_file(path: Path) -> tuple[int, str]:
    return path.stat().st_size, file_sha256(path)


#: The lock file of a scratch folder in use, and how old a folder without one must be to be removed.


class LocalStorage:
    """``Storage`` in a local folder: object ``a/b/c.ext`` is the file ``<root>/a/b/c.ext``."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root).resolve()
        self._tmp = self.root / ".tmp"

    def path(self, key: str) -> Path:
        """The file of ``key``; raises ``StorageError`` for a malformed key or one resolving outside."""
        path = (self.root / check_key(key)).resolve()
        if not path.is_relative_to(self.root) or path == self.root:
            raise StorageError(f"key {key!r} resolves outside the storage root")
        return path

    def _temp_file(self, suffix: str) -> Path:
        self._tmp.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix="obj-", suffix=suffix, dir=self._tmp)
        os.close(fd)
        return Path(name)

    def _place(self, source: Path, key: str) -> Path:
        target = self.path(key)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(source, target)
        _fsync_dir(target.parent)
        return target

    def create(self, key: str) -> _LocalPending:
        target = self.path(key)
        return _LocalPending(self, key, self._temp_file(target.suffix))

    def put_file(self, key: str, path: Path) -> StoredObject:
        with open(path, "rb") as handle:
            os.fsync(handle.fileno())
        size, sha256 = _hash_file(path)
        self._place(Path(path), key)
        return StoredObject(key, size, sha256)

    def scratch(self) -> contextlib.AbstractContextManager[Path]:
        return held_scratch(self._tmp)

    def remove_stale_scratch(self) -> int:
        return remove_stale_scratch(self._tmp)

    def _work_path(self, key: str) -> Path:
        path = (self.root / ".work" / check_key(key)).resolve()
        if not path.is_relative_to(self.root / ".work"):
            raise StorageError(f"key {key!r} resolves outside the storage root")
        return path

    def work_folder(self, key: str) -> Path:
        path = self._work_path(key)
        path.mkdir(parents=True, exist_ok=True)
        return path

    def remove_work_folder(self, key: str) -> None:
        shutil.rmtree(self._work_path(key), ignore_errors=True)

    def open(self, key: str) -> BinaryIO:
        return open(self.path(key), "rb")

    def local_path(self, key: str) -> Path:
        path = self.path(key)
        if not path.is_file():
            raise FileNotFoundError(f"no object {key!r} in storage")
        return path

    def exists(self, key: str) -> bool:
        return self.path(key).is_file()

    def delete(self, key: str) -> None:
        self.path(key).unlink(missing_ok=True)

    def open_part(self, key: str, offset: int) -> _LocalPart:
        path = self.path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        handle = os.fdopen(os.open(path, os.O_RDWR | os.O_CREAT, 0o600), "r+b")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            handle.close()
            if exc.errno in (errno.EAGAIN, errno.EACCES):
                raise PartBusy(f"another chunk of {key!r} is being written") from exc
            raise
        size = os.fstat(handle.fileno()).st_size
        if size < offset:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
            handle.close()
            raise StorageError(f"part {key!r} has {size} bytes, fewer than the offset {offset}")
        return _LocalPart(handle, offset)

    def part_size(self, key: str) -> int:
        path = self.path(key)
        return path.stat().st_size if path.is_file() else 0

    def finish_part(self, key: str, target: str, expected_sha256: str | None = None) -> StoredObject:
        source = self.path(key)
        size, sha256 = _hash_file(source)
        if expected_sha256 is not None and sha256 != expected_sha256:
            raise ChecksumMismatch(key, expected_sha256, sha256)
        self._place(source, target)
        return StoredObject(target, size, sha256)


class _LocalPending:
    def __init__(self, storage: LocalStorage, key: str, temp: Path) -> None:
        self._storage = storage
        self.key = key
        self._temp = temp
        self._handle: BinaryIO | None = open(temp, "wb")
        self._digest = hashlib.sha256()
        self.size_bytes = 0

    @property
    def local_path(self) -> Path:
        if self._handle is not None:
            self._handle.flush()
        return self._temp

    def write(self, data: bytes) -> None:
        if self._handle is None:
            raise StorageError(f"{self.key!r} is closed")
        self._handle.write(data)
        self._digest.update(data)
        self.size_bytes += len(data)

    def commit(self) -> StoredObject:
        if self._handle is None:
            raise StorageError(f"{self.key!r} is closed")
        self._handle.flush()
        os.fsync(self._handle.fileno())
        self._handle.close()
        self._handle = None
        self._storage._place(self._temp, self.key)
        return StoredObject(self.key, self.size_bytes, self._digest.hexdigest())

    def abort(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None
            self._temp.unlink(missing_ok=True)

    def __enter__(self) -> _LocalPending:
        return self

    def __exit__(self, *exc_info) -> None:
        self.abort()


class _LocalPart:
    def __init__(self, handle: BinaryIO, offset: int) -> None:
        self._handle = handle
        self.offset = offset
        self.size_bytes = 0
        self._started = False

    def write(self, data: bytes) -> None:
        if not self._started:
            self._handle.truncate(self.offset)
            self._handle.seek(self.offset)
            self._started = True
        self._handle.write(data)
        self.size_bytes += len(data)

    def release(self) -> None:
        if not self._handle.closed:
            fcntl.flock(self._handle.fileno(), fcntl.LOCK_UN)
            self._handle.close()

    def commit(self) -> int:
        self._handle.flush()
        os.fsync(self._handle.fileno())
        return self.offset + self.size_bytes

    def abort(self) -> None:
        if not self._handle.closed and self._started:
            self._handle.flush()
            self._handle.truncate(self.offset)
        self.release()
