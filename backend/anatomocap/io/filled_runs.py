"""Filled samples (a temporal model's bridged gaps) as text, for the marker files that carry them.

``Trajectories.metadata["filled"]`` lists runs ``{"marker", "first_frame", "last_frame"}`` (0-based frame
indices, inclusive; ``anatomocap.core.reconstruction.filled_runs``). The files write each run as
``NAME:FIRST-LAST`` (one string per run; the TRC's first line and the CSV's comment join them with ``;``):
the TRC's first line gets a field ``FILLED=...``, the CSV a comment line ``# FILLED ...``, the C3D the
parameter ``ANATOMOCAP:FILLED``. A file whose markers were never filled carries no such field.
"""

from __future__ import annotations

from anatomocap.core.errors import InvalidTrajectories

#: The key of the runs in ``Trajectories.metadata``.
FILLED_KEY = "filled"


def run_strings(runs: list[dict]) -> list[str]:
    """``NAME:FIRST-LAST`` per run.

    Raises:
        InvalidTrajectories: a marker name holding ``;``, ``:`` or white space other than a blank.
    """
    bad = sorted({r["marker"] for r in runs if any(ch in r["marker"] for ch in ";:\t\r\n")})
    if bad:
        raise InvalidTrajectories(f"marker names with filled samples cannot hold ';', ':', tabs or line breaks: "
                                  f"{bad}", names=bad)
    return [f"{r['marker']}:{int(r['first_frame'])}-{int(r['last_frame'])}" for r in runs]


def parse_run_strings(items: list[str], source: str) -> list[dict]:
    """Runs from ``run_strings``' output (empty strings are skipped).

    Raises:
        InvalidTrajectories: an item that is not ``NAME:FIRST-LAST`` with 0 ≤ FIRST ≤ LAST.
    """
    runs = []
    for item in (i.strip() for i in items):
        if not item:
            continue
        name, _, frames = item.rpartition(":")
        first, _, last = frames.partition("-")
        if not (name and first.isdigit() and last.isdigit() and int(first) <= int(last)):
            raise InvalidTrajectories(f"{source}: filled-samples entry {item!r} is not NAME:FIRST-LAST",
                                      source=source, entry=item)
        runs.append({"marker": name, "first_frame": int(first), "last_frame": int(last)})
    return runs
