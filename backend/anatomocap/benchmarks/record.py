"""Recording benchmark figures in ``docs/benchmarks.md``, one replaceable section per benchmark."""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import re
from collections.abc import Callable
from importlib.resources import files
from pathlib import Path

from anatomocap.io._files import atomic_path

#: The repository's benchmark page.
BENCHMARKS_MD = Path(__file__).resolve().parents[3] / "docs" / "benchmarks.md"

_TITLE = "# Benchmarks\n\nFigures printed by the benchmark scripts, each section rewritten by its own run.\n"


def machine_description() -> str:
    """CPU model, core count and Python version of this machine, for the record."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical cores, Python {platform.python_version()}"


def today() -> str:
    return _dt.date.today().isoformat()


def record_section(name: str, markdown: str, path: Path = BENCHMARKS_MD) -> None:
    """Replace (or append) the section ``name`` of the benchmark page with ``markdown``.

    A section runs from its ``<!-- bench:NAME -->`` marker to the next marker or the end of the file.
    """
    text = path.read_text(encoding="utf-8") if path.exists() else _TITLE
    marker = f"<!-- bench:{name} -->"
    block = f"{marker}\n{markdown.strip()}\n\n"
    pattern = re.compile(re.escape(marker) + r".*?(?=<!-- bench:|\Z)", re.S)
    text = pattern.sub(lambda _: block, text) if marker in text else text.rstrip("\n") + "\n\n" + block
    with atomic_path(path) as tmp:
        tmp.write_text(text.rstrip("\n") + "\n", encoding="utf-8")


def record_data_file(data_file: tuple[str, str], document: dict) -> None:
    """Write a benchmark's figures that the package reads (``(package, relative path)``, JSON) atomically."""
    with atomic_path(Path(str(files(data_file[0]).joinpath(data_file[1])))) as tmp:
        tmp.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")


def seeded_main(description: str, run: Callable[[int, bool], object]) -> None:
    """The command line of a benchmark run as ``run(seed, record)``: ``--seed N`` (default 0), ``--record``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record", action="store_true")
    args = parser.parse_args()
    run(args.seed, args.record)
