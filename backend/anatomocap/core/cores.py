"""The cores this process may use: the default number of workers wherever work runs one per core."""

from __future__ import annotations

import os


def usable_cores() -> int:
    """Cores this process may run on: its CPU affinity (which ``taskset`` sets), or where the platform has
    none, the machine's cores; at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)
