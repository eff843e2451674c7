"""Peak resident memory of another process (``/proc/PID/status`` VmRSS), sampled while a block runs."""

from __future__ import annotations

import threading
import time
from pathlib import Path


def rss_bytes(pid: int) -> int:
    """Resident memory of process ``pid`` now, bytes (Linux)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError(f"no VmRSS for process {pid}")


class PeakRss:
    """``with PeakRss(pid) as memory: ...``: the process's resident memory when made (``baseline_bytes``) and
    its largest reading, every ``interval_s``, until the block ends (``peak_bytes``); with ``tree`` the
    process's and its descendants' together (:func:`tree_rss_bytes`)."""

    def __init__(self, pid: int, interval_s: float = 0.01, *, tree: bool = False) -> None:
        self.pid = pid
        self.interval_s = interval_s
        self._measure = tree_rss_bytes if tree else rss_bytes
        self.baseline_bytes = self._measure(pid)
        self.peak_bytes = self.baseline_bytes
        self._done = threading.Event()
        self._sampler = threading.Thread(target=self._sample, daemon=True)

    def __enter__(self) -> PeakRss:
        self._sampler.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self._done.set()
        self._sampler.join()

    def _sample(self) -> None:
        while not self._done.is_set():
            self.peak_bytes = max(self.peak_bytes, self._measure(self.pid))
            time.sleep(self.interval_s)

    @property
    def baseline_mib(self) -> float:
        return self.baseline_bytes / (1 << 20)

    @property
    def above_baseline_mib(self) -> float:
        """How far the peak rose above the baseline, MiB."""
        return (self.peak_bytes - self.baseline_bytes) / (1 << 20)


def tree_rss_bytes(pid: int) -> int:
    """Resident memory of process ``pid`` and all its descendants now, summed, bytes (Linux; pages shared
    between them, as a fork server's with its children, counted in each)."""
    parents: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    total, pending = 0, [pid]
    while pending:
        current = pending.pop()
        try:
            total += rss_bytes(current)
        except (OSError, RuntimeError):
            continue
        pending += parents.get(current, [])
    return total
