"""Starting worker processes from wherever a stage runs, a Celery pool process included."""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Iterator


@contextlib.contextmanager
def children_allowed() -> Iterator[None]:
    """Let this process start child processes even if it is one of Celery's pool processes: those are
    daemonic, and multiprocessing refuses children to a daemonic process lest they outlive it (the children a
    stage starts end by themselves: detection processes once the process that started them is gone, IK chunks
    once their chunk is solved); and their authentication key is billiard's, which a fork server's start-up
    cannot pickle (it is taken as multiprocessing's own, the same bytes)."""
    process = multiprocessing.current_process()
    saved = dict(process._config)
    process._config["daemon"] = False
    process._config["authkey"] = multiprocessing.process.AuthenticationString(bytes(process.authkey))
    try:
        yield
    finally:
        process._config.update(saved)
