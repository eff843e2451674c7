"""Scratch folders under the storage's ``.tmp``: a stage's outputs are written there before they move into
storage. A folder in use is held by a shared lock on ``<folder>.held`` beside it, released by the kernel when
its process dies, so the sweep tells a killed worker's folders from live ones (:func:`remove_stale_scratch`)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

LOCK_SUFFIX = ".held"
#: A folder without a lock file (made before locks, or by a process killed between making and locking it) is
#: stale once it is this old, seconds.
UNLOCKED_SCRATCH_AGE_S = 3600


@contextlib.contextmanager
def held_scratch(tmp: Path) -> Iterator[Path]:
    """A new scratch folder under ``tmp``, held while the block runs, then removed with its lock file."""
    tmp.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix="scratch-", dir=tmp))
    lock = folder.with_name(folder.name + LOCK_SUFFIX)
    holder = os.open(lock, os.O_CREAT | os.O_RDWR, 0o600)
    try:
        fcntl.flock(holder, fcntl.LOCK_SH)
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        lock.unlink(missing_ok=True)
        os.close(holder)


def remove_stale_scratch(tmp: Path) -> int:
    """Remove the scratch folders under ``tmp`` whose lock is free, or that have none and are older than
    :data:`UNLOCKED_SCRATCH_AGE_S`; returns how many."""
    removed = 0
    for folder in tmp.glob("scratch-*") if tmp.is_dir() else ():
        if folder.suffix == LOCK_SUFFIX:
            continue
        lock = folder.with_name(folder.name + LOCK_SUFFIX)
        try:
            holder = os.open(lock, os.O_RDWR)
        except FileNotFoundError:
            try:
                stale = time.time() - folder.stat().st_mtime > UNLOCKED_SCRATCH_AGE_S
            except FileNotFoundError:
                continue
        else:
            try:
                fcntl.flock(holder, fcntl.LOCK_EX | fcntl.LOCK_NB)
                stale = True
            except BlockingIOError:
                stale = False
            finally:
                os.close(holder)
        if stale:
            shutil.rmtree(folder, ignore_errors=True)
            lock.unlink(missing_ok=True)
            removed += 1
    return removed
