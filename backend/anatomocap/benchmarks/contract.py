"""The API against its own OpenAPI document (issue 16): the Schemathesis test of the suite, run and counted.

Runs ``tests/api/test_schemathesis.py`` (every operation, a few generated requests each, valid and invalid, as
a lab manager on the embedded default; checks: no 5xx, every status documented for its operation) with
pytest in a child process and reads its JUnit report: operations run, those that answered a server error or
an undocumented status, and the wall time.

    python -m anatomocap.benchmarks.contract [--record]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
TEST = "tests/api/test_schemathesis.py"


def run() -> dict:
    """Run the test file; per operation whether it passed, and the failures' first lines."""
    with tempfile.TemporaryDirectory(prefix="contract-") as tmp:
        report = Path(tmp) / "junit.xml"
        started = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pytest", TEST, "-q", "-p", "no:cacheprovider",
                               f"--junitxml={report}"], cwd=REPO, capture_output=True, text=True)
        wall_s = time.perf_counter() - started
        if not report.exists():
            raise SystemExit(f"pytest wrote no report (status {done.returncode}):\n{done.stdout[-2000:]}"
                             f"{done.stderr[-2000:]}")
        cases = ElementTree.parse(report).getroot().iter("testcase")
        failures: dict[str, str] = {}
        total = 0
        for case in cases:
            total += 1
            problem = case.find("failure")
            if problem is None:
                problem = case.find("error")
            if problem is not None:
                failures[case.get("name", "?")] = (problem.get("message") or "").splitlines()[0][:200]
    server_errors = [name for name, text in failures.items() if "Server error" in text or "5xx" in text]
    undocumented = [name for name, text in failures.items() if "Undocumented" in text or "status code" in text]
    return {"operations": total, "failures": failures, "server_errors": server_errors,
            "undocumented": undocumented, "wall_s": wall_s}


def main(argv: list[str] | None = None) -> None:
    from anatomocap.benchmarks.record import machine_description, record_section, today

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="rewrite this section of docs/benchmarks.md")
    args = parser.parse_args(argv)
    load = os.getloadavg()
    figures = run()
    other = sorted(set(figures["failures"]) - set(figures["server_errors"]) - set(figures["undocumented"]))
    lines = [
        "## Schemathesis: the API against its own OpenAPI document",
        "",
        f"Produced by `python -m anatomocap.benchmarks.contract` on {today()}. Machine: {machine_description()}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start (the machine is shared).",
        "",
        f"`{TEST}` as CI runs it (the embedded default, a lab manager's token; explicit examples and generated "
        "requests, valid and invalid, a few per operation; checks `not_a_server_error` and "
        "`status_code_conformance`).",
        "",
        f"- operations run: {figures['operations']}, in {figures['wall_s']:.0f} s",
        f"- answered a server error (5xx): {len(figures['server_errors'])}"
        + (f" ({', '.join(figures['server_errors'])})" if figures["server_errors"] else ""),
        f"- answered a status their operation does not document: {len(figures['undocumented'])}"
        + (f" ({', '.join(figures['undocumented'])})" if figures["undocumented"] else ""),
        f"- other failures: {len(other)}" + (f" ({', '.join(other)})" if other else ""),
    ]
    print("\n".join(lines))
    if args.record:
        record_section("schemathesis", "\n".join(lines))


if __name__ == "__main__":
    main()
