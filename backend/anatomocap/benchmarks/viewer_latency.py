"""Latency from the review page's ``PUT /trials/{id}/viewer/state`` to the 3D scene's update (issue 16).

The lab deployment's processes, as docker-compose.yml runs them: two API processes (uvicorn on
``anatomocap.api.app:asgi_app``) and one viewer process (``anatomocap viewer``) on one database — the embedded
SQLite file, or the PostgreSQL database ``--database-url`` names (empty; migrated here) — with the SIMULATED
example trial processed. One browser session (its cookie on both APIs, as behind a load balancer) has the
trial's 3D view open through a websocket client (``anatomocap.viewer.probe``); each request moves it to
another frame with another marker selected, through the two APIs in turn, and the time is taken from the
moment the PUT is sent until the websocket delivers that marker's sphere at that frame's position (so it
includes the PUT's own round trip, which is printed apart).

    python -m anatomocap.benchmarks.viewer_latency [--requests 60] [--database-url URL] [--record]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

GOAL_MS = 100.0


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def prepare_example(settings) -> tuple[int, str, str]:
    """The migrated database with the example trial processed: its id, the admin's name and password."""
    from anatomocap.db.base import utcnow
    from anatomocap.db.migrate import upgrade_database
    from anatomocap.db.session import Database
    from anatomocap.services.auth import Passwords
    from anatomocap.services.example import create_example
    from anatomocap.services.runner import run_inline
    from anatomocap.services.storage import LocalStorage

    upgrade_database(settings.database_url)
    database = Database.from_settings(settings)
    storage = LocalStorage(settings.storage_dir)
    try:
        with tempfile.TemporaryDirectory() as scratch, database.sessions() as db:
            example = create_example(db, storage, Passwords(1, 8, 1), Path(scratch), utcnow())
        run_inline(database, storage, example.job.id)
    finally:
        database.dispose()
    return example.trial_id, example.admin_username, example.admin_password


def wait_started(ready, process: subprocess.Popen, what: str, timeout_s: float = 90.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not ready():
        if process.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"{what} did not start")
        time.sleep(0.1)


@contextmanager
def api_processes(count: int, environment: dict[str, str]) -> Iterator[tuple[list[str], list[subprocess.Popen]]]:
    """``count`` uvicorn processes of the API (``anatomocap.api.app:asgi_app``, as docker-compose.yml runs it) on
    free loopback ports; yields their ``…/api/v1`` base URLs and the processes once each answers its health
    check."""
    import httpx

    ports = [free_port() for _ in range(count)]
    processes = [subprocess.Popen([sys.executable, "-m", "uvicorn", "--factory", "anatomocap.api.app:asgi_app",
                                   "--no-server-header", "--no-proxy-headers", "--host", "127.0.0.1",
                                   "--port", str(port), "--log-level", "warning"], env=environment)
                 for port in ports]
    bases = [f"http://127.0.0.1:{port}/api/v1" for port in ports]
    try:
        for base, process in zip(bases, processes, strict=True):
            def healthy(base=base) -> bool:
                try:
                    return httpx.get(f"{base}/health", timeout=5).status_code == 200
                except httpx.TransportError:
                    return False
            wait_started(healthy, process, f"the API at {base}")
        yield bases, processes
    finally:
        for process in processes:
            _stop(process)


def _stop(process: subprocess.Popen) -> None:
    process.terminate()
    process.wait(timeout=30)


def measure(requests: int, workdir: Path, database_url: str = "") -> dict:
    """Start the processes, open the 3D view, send ``requests`` PUTs; the latencies in milliseconds."""
    import httpx

    from anatomocap.cli.serve import viewer_command
    from anatomocap.core.markerset import RRIS40_LABELS
    from anatomocap.settings import Settings
    from anatomocap.viewer.probe import cookie_header, open_viewer, receive, selected_position

    viewer_port = free_port()
    settings = Settings(data_dir=workdir / "data", database_url=database_url, viewer_port=viewer_port)
    trial_id, admin, password = prepare_example(settings)
    env = os.environ | {"ANATOMOCAP_DATA_DIR": str(settings.data_dir), "ANATOMOCAP_DATABASE_URL":
                        settings.database_url, "ANATOMOCAP_VIEWER_PORT": str(viewer_port)}
    with ExitStack() as stack:
        bases, _ = stack.enter_context(api_processes(2, env))
        viewer = subprocess.Popen(viewer_command("127.0.0.1", viewer_port), env=env, stdout=subprocess.DEVNULL)
        stack.callback(_stop, viewer)

        def listening() -> bool:
            try:
                return httpx.get(f"http://127.0.0.1:{viewer_port}/", timeout=5).status_code == 200
            except httpx.TransportError:
                return False
        wait_started(listening, viewer, "the viewer")
        login = httpx.post(f"{bases[0]}/auth/login", json={"username": admin, "password": password})
        login.raise_for_status()
        headers = {"X-CSRF-Token": login.json()["csrf_token"]}
        apis = [httpx.Client(base_url=base, cookies=login.cookies, headers=headers, timeout=30) for base in bases]
        trial = f"/trials/{trial_id}"
        markers = apis[0].get(f"{trial}/markers", params={"format": "json"}).json()
        points_m = np.array([[p if p is not None else [np.nan] * 3 for p in frame]
                             for frame in markers["positions_mm"]]) / 1e3
        rng = np.random.default_rng(0)
        update_ms, put_ms, after_ms = [], [], []
        with open_viewer(viewer_port, trial, cookie_header(apis[0])) as websocket:
            receive(websocket, lambda r: "/markers/pickable" in r.names(), 60)
            for index in range(requests):
                frame = int(rng.integers(len(points_m)))
                label = RRIS40_LABELS[index % len(RRIS40_LABELS)]
                expected = points_m[frame, RRIS40_LABELS.index(label)]
                if not np.isfinite(expected).all():
                    continue

                def is_update(message, label=label, expected=expected) -> bool:
                    position = selected_position(message, label)
                    return position is not None and np.allclose(position, expected, atol=1e-6)

                sent = time.perf_counter()
                apis[index % 2].put(f"{trial}/viewer/state", json={"frame": frame, "selected": [label]}
                                    ).raise_for_status()
                answered = time.perf_counter()
                received = receive(websocket, lambda r, f=is_update: any(f(m) for _, m in r.messages), 10)
                arrived = next((t for t, m in received.messages if is_update(m)), None)
                if arrived is None:
                    raise SystemExit(f"frame {frame} never reached the viewer's client")
                update_ms.append((arrived - sent) * 1e3)
                put_ms.append((answered - sent) * 1e3)
                after_ms.append((arrived - answered) * 1e3)
                time.sleep(0.05)
        for api in apis:
            api.close()
    backend = "PostgreSQL" if settings.database_url.startswith("postgresql") else "SQLite (embedded)"
    return {"backend": backend, "update_ms": update_ms, "put_ms": put_ms, "after_ms": after_ms,
            "poll_s": settings.viewer_poll_s}


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q))


def main(argv: list[str] | None = None) -> None:
    from anatomocap.benchmarks.record import machine_description, record_section, today

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=60)
    parser.add_argument("--database-url", default="", help="an empty PostgreSQL database (default: SQLite)")
    parser.add_argument("--record", action="store_true", help="rewrite this section of docs/benchmarks.md")
    args = parser.parse_args(argv)
    runs = []
    load = os.getloadavg()
    urls = [""] + ([args.database_url] if args.database_url else [])
    for url in urls:
        with tempfile.TemporaryDirectory(prefix="viewer-latency-") as tmp:
            runs.append(measure(args.requests, Path(tmp), url))
    lines = [
        "## 3D viewer: from the page's PUT to the scene update (two API processes, one viewer process)",
        "",
        f"Produced by `python -m anatomocap.benchmarks.viewer_latency --requests {args.requests}"
        f"{' --database-url …' if args.database_url else ''}` on {today()}. Machine: {machine_description()}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start (the machine is shared).",
        "",
        "Two `uvicorn anatomocap.api.app:asgi_app` processes and one `anatomocap viewer` process on one database, "
        "the SIMULATED example trial; one browser session's cookie on both APIs and the trial's 3D view open "
        "through a websocket client. Each PUT moves the view to a random frame with one marker selected, "
        "through the APIs in turn; the time runs from sending the PUT to the websocket delivering that "
        f"marker's sphere at that frame's position (the viewer reads the states every {runs[0]['poll_s'] * 1e3:.0f} "
        "ms while a view is open). The PUT's own round trip is part of it and shown apart, as is the viewer's "
        "share: from the PUT's answer to the scene update.",
        "",
        "| database | PUTs | PUT → scene p50 ms | p95 ms | max ms | PUT round trip p50 ms | p95 ms | "
        "answer → scene p50 ms | p95 ms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        update, put, after = run["update_ms"], run["put_ms"], run["after_ms"]
        lines.append(f"| {run['backend']} | {len(update)} | {statistics.median(update):.0f} | "
                     f"{_percentile(update, 95):.0f} | {max(update):.0f} | {statistics.median(put):.0f} | "
                     f"{_percentile(put, 95):.0f} | {statistics.median(after):.0f} | {_percentile(after, 95):.0f} |")
    lines.append("")
    for run in runs:
        p95 = _percentile(run["update_ms"], 95)
        verdict = "met" if p95 <= GOAL_MS else "missed"
        lines.append(f"- {run['backend']}: p95 {p95:.0f} ms against the goal of ≤ {GOAL_MS:.0f} ms: {verdict}.")
    print("\n".join(lines))
    if args.record:
        record_section("viewer-latency", "\n".join(lines))


if __name__ == "__main__":
    main()
