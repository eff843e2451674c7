"""Load benchmark of the API (not a test): concurrent clients on loopback reading trial lists and results.

It starts the embedded service itself (``python -m anatomocap.cli serve``: one uvicorn process, one worker, the
SQLite database and broker) on a fresh data folder with the SIMULATED example trial processed and extra
trials to list, then runs a bounded number of clients (httpx, asyncio) for a bounded time, each cycling
through: the health check (the same-run baseline: a request that does one trivial query, so that the others
can be read against the machine's load at the time), the trial list (50 per page), one trial, its markers as
JSON and TRC, and its report. Prints
p50/p95/p99 latency per request kind and overall, throughput and errors; ``--record`` writes the figures
into docs/benchmarks.md (section ``api-load``) with the machine and date.

    python -m anatomocap.benchmarks.api_load --clients 16 --seconds 20 --record
"""

from __future__ import annotations

import argparse
import asyncio
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.db.base import utcnow
from anatomocap.db.enums import Role, TrialKind
from anatomocap.db.migrate import upgrade_database
from anatomocap.db.models import Trial
from anatomocap.db.session import Database
from anatomocap.services import trials
from anatomocap.services.auth import Passwords
from anatomocap.services.common import Actor
from anatomocap.services.example import create_example
from anatomocap.services.queue import REQUEST_PUBLISH_RETRY, Dispatcher, celery_app
from anatomocap.services.storage import LocalStorage
from anatomocap.settings import Settings

PAGE = 50


def _prepare(data_dir: Path, extra_trials: int) -> tuple[str, str, int]:
    """Database, example (admin with a random password) and extra trials; returns login and trial id."""
    settings = Settings(data_dir=data_dir)
    upgrade_database(settings.database_url)
    database = Database.from_settings(settings)
    passwords = Passwords(settings.argon2_time_cost, settings.argon2_memory_kib, settings.argon2_parallelism)
    try:
        with tempfile.TemporaryDirectory() as scratch, database.sessions() as db:
            example = create_example(
                db, LocalStorage(settings.storage_dir), passwords, Path(scratch), utcnow()
            )
            trial = db.get_one(Trial, example.trial_id)
            actor = Actor(user_id=example.job.created_by_id, role=Role.admin, lab_id=None)
            for index in range(extra_trials):
                trials.create_trial(
                    db,
                    actor,
                    session_id=trial.session_id,
                    rig_id=trial.calibration.rig_id,
                    kind=TrialKind.dynamic,
                    name=f"SIMULATED listing trial {index}",
                    frame_rate=trial.frame_rate,
                    notes="",
                )
    finally:
        database.dispose()
    dispatcher = Dispatcher(celery_app(settings), REQUEST_PUBLISH_RETRY)
    dispatcher.send(example.dispatch)
    dispatcher.close()
    return example.admin_username, example.admin_password, example.trial_id


def _start_server(data_dir: Path, port: int, log: Path) -> subprocess.Popen:
    command = [
        sys.executable,
        "-m",
        "anatomocap.cli",
        "serve",
        "--no-example",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--data-dir",
        str(data_dir),
    ]
    with open(log, "wb") as output:
        return subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT, start_new_session=True)


def _wait(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise SystemExit(f"timed out waiting for {what}")
        time.sleep(0.2)


def _healthy(base_url: str) -> bool:
    try:
        return httpx.get(f"{base_url}/api/v1/health", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


async def _client(
    http: httpx.AsyncClient,
    paths: list[tuple[str, str]],
    deadline: float,
    offset: int,
    samples: dict[str, list[float]],
    errors: list[str],
    sizes: dict[str, int],
) -> None:
    index = offset
    while time.monotonic() < deadline:
        kind, path = paths[index % len(paths)]
        index += 1
        started = time.perf_counter()
        try:
            response = await http.get(path)
            body = await response.aread()
        except httpx.HTTPError as exc:
            errors.append(f"{kind}: {type(exc).__name__}")
            continue
        elapsed = time.perf_counter() - started
        if response.status_code != 200:
            errors.append(f"{kind}: HTTP {response.status_code}")
            continue
        samples[kind].append(elapsed)
        sizes[kind] = sizes.get(kind, 0) + len(body)


def _percentile(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[q - 1] if len(values) > 1 else values[0]


async def _load(base_url: str, token: str, trial_id: int, clients: int, seconds: float):
    paths = [
        ("health (baseline)", "/health"),
        ("trial list", f"/trials?limit={PAGE}"),
        ("trial", f"/trials/{trial_id}"),
        ("markers json", f"/trials/{trial_id}/markers?format=json"),
        ("markers trc", f"/trials/{trial_id}/markers?format=trc"),
        ("report", f"/trials/{trial_id}/report"),
    ]
    samples: dict[str, list[float]] = {kind: [] for kind, _ in paths}
    errors: list[str] = []
    sizes: dict[str, int] = {}
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(
        base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {token}"}, limits=limits, timeout=60
    ) as http:
        started = time.monotonic()
        await asyncio.gather(
            *(_client(http, paths, started + seconds, i, samples, errors, sizes) for i in range(clients))
        )
        elapsed = time.monotonic() - started
    return samples, errors, sizes, elapsed


def _table(samples: dict[str, list[float]], elapsed: float) -> list[str]:
    rows = ["| request | count | p50 ms | p95 ms | p99 ms | req/s |", "|---|---|---|---|---|---|"]
    every = [v for values in samples.values() for v in values]
    for kind, values in [*samples.items(), ("all", every)]:
        rows.append(
            f"| {kind} | {len(values):,} | {_percentile(values, 50) * 1e3:.1f} | "
            f"{_percentile(values, 95) * 1e3:.1f} | {_percentile(values, 99) * 1e3:.1f} | "
            f"{len(values) / elapsed:,.0f} |"
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clients", type=int, default=16, help="concurrent clients (connections)")
    parser.add_argument("--seconds", type=float, default=20.0, help="duration of the load")
    parser.add_argument("--trials", type=int, default=60, help="trials in the database besides the example")
    parser.add_argument("--port", type=int, default=8765)
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    args = parser.parse_args()
    if not 1 <= args.clients <= 256 or not 0 < args.seconds <= 600:
        raise SystemExit("--clients must be 1..256 and --seconds 0..600")

    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="anatomocap-bench-") as folder:
        data_dir = Path(folder) / "data"
        username, password, trial_id = _prepare(data_dir, args.trials)
        base_url = f"http://127.0.0.1:{args.port}"
        server = _start_server(data_dir, args.port, Path(folder) / "serve.log")
        try:
            _wait(lambda: _healthy(base_url), 60, "the server")
            token = httpx.post(
                f"{base_url}/api/v1/auth/token", data={"username": username, "password": password}
            ).json()["access_token"]
            headers = {"Authorization": f"Bearer {token}"}
            _wait(
                lambda: (
                    httpx.get(f"{base_url}/api/v1/trials/{trial_id}", headers=headers).json()["status"]
                    == "processed"
                ),
                120,
                "the example trial to be processed",
            )
            samples, errors, sizes, elapsed = asyncio.run(
                _load(base_url, token, trial_id, args.clients, args.seconds)
            )
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=60)
    total = sum(len(v) for v in samples.values())
    table = _table(samples, elapsed)
    summary = (
        f"{total:,} requests in {elapsed:.1f} s from {args.clients} concurrent clients: "
        f"{total / elapsed:,.0f} requests/s, {sum(sizes.values()) / elapsed / 1e6:.1f} MB/s of bodies, "
        f"{len(errors)} errors"
    )
    print("\n".join(table))
    print(summary)
    if errors:
        print("errors:", sorted(set(errors))[:10])
    if args.record:
        bodies = ", ".join(
            f"{kind} {sizes[kind] / len(samples[kind]) / 1e3:,.0f} kB" for kind in samples if samples[kind]
        )
        markdown = "\n".join(
            [
                "## API load (embedded service)",
                "",
                f"Produced by `python -m anatomocap.benchmarks.api_load --clients {args.clients} "
                f"--seconds {args.seconds:g}` on {today()}. Machine: {machine_description()}; load average "
                f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start (the machine is shared).",
                "",
                "Server: `anatomocap serve` as shipped (one uvicorn process, SQLite database, local storage; "
                f"the worker idle), on loopback; {args.trials + 1} trials in the database, the listed page "
                f"holds {PAGE}. Client: httpx (asyncio) on the same machine, each of the {args.clients} "
                "clients cycling through the requests below (markers: 40 markers × 180 frames of the "
                f"SIMULATED example; bodies: {bodies}). Latency is the full request (headers and body) as "
                "the client sees it.",
                "",
                *table,
                "",
                f"- {summary}.",
            ]
        )
        record_section("api-load", markdown)
        print("recorded in docs/benchmarks.md")


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    main()
