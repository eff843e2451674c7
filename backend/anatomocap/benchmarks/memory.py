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
    its largest reading, every ``interval_s``, until the block ends (``peak_bytes``)."""

    def __init__(self, pid: int, interval_s: float = 0.01) -> None:
        self.pid = pid
        self.interval_s = interval_s
        self.baseline_bytes = rss_bytes(pid)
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
            self.peak_bytes = max(self.peak_bytes, rss_bytes(self.pid))
            time.sleep(self.interval_s)

    @property
    def baseline_mib(self) -> float:
        return self.baseline_bytes / (1 << 20)

    @property
    def above_baseline_mib(self) -> float:
        """How far the peak rose above the baseline, MiB."""
        return (self.peak_bytes - self.baseline_bytes) / (1 << 20)
