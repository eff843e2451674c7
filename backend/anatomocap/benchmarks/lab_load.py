"""The review page's requests from many browsers at once, on the lab deployment and the embedded default
(issue #34; not a test).

Two configurations on this machine, each on a fresh database with the SIMULATED example trial processed:

- **lab**: as docker-compose.yml runs it: PostgreSQL (a new database on ``--postgres``, dropped afterwards),
  Redis as the broker, two API processes (``uvicorn --factory anatomocap.api.app:asgi_app``); the clients are
  spread over the two as a load balancer would;
- **embedded**: the default of ``anatomocap serve``: one API process on the SQLite database and broker.

Each of ``--clients`` clients is one open review page (httpx, asyncio, its own connection): it asks for what
the page asks for on opening — the trial, then its jobs (the status the page shows), the report and the
markers in the compact binary form (``format=f32``) at once, as the browser does — then waits ``--think-s``
(the page's polling interval) and opens it again, for ``--seconds``. Latency is the full request (headers
and body) as the client sees it; p50/p95/p99 per request and the errors are printed, and ``--record`` writes
them into docs/benchmarks.md (section ``lab-load``) with the machine, date and load average.

``--cost N`` measures instead what each request costs the server: one API process per configuration, N
sequential requests of each kind (after a few to warm up), and the API process's CPU time over them
(``/proc/PID/stat``, user + system, in clock ticks of 10 ms: N of a few hundred) divided by N: milliseconds
of server CPU per request. Other work on the machine disturbs it far less than latency, though still by
±20 % on a loaded 2-core machine: compare runs made back to back. (The database server's CPU is not in it.)

    python -m anatomocap.benchmarks.lab_load [--clients 50] [--seconds 30] [--think-s 1.5] [--record]
    python -m anatomocap.benchmarks.lab_load --cost 300 [--only lab]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

import httpx
import numpy as np

from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.benchmarks.viewer_latency import api_processes, prepare_example

#: p95 goal of every request but the markers document (issue #34), milliseconds.
GOAL_MS = 100.0
REQUESTS = ("trial", "job status", "report", "markers f32")
_WARM_UP = 20


@contextmanager
def _postgres_database(server_url: str) -> Iterator[str]:
    """A new, empty PostgreSQL database on the server ``server_url`` names (its ``postgres`` database), dropped
    on leaving; yields its SQLAlchemy URL."""
    import psycopg

    name = f"anatomocap_lab_load_{os.getpid()}"
    with psycopg.connect(server_url, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://{server_url.split('://', 1)[1].rsplit('/', 1)[0]}/{name}"
    finally:
        with psycopg.connect(server_url, autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def _request_paths(trial_id: int) -> dict[str, tuple[str, dict | None]]:
    """Each request of the review page (``REQUESTS``) and /health: its path and query."""
    return {"trial": (f"/trials/{trial_id}", None), "job status": ("/jobs", {"trial_id": trial_id, "limit": 5}),
            "report": (f"/trials/{trial_id}/report", None),
            "markers f32": (f"/trials/{trial_id}/markers", {"format": "f32"}), "health": ("/health", None)}


async def _page(http: httpx.AsyncClient, trial_id: int, samples: dict[str, list[float]], errors: list[str]) -> None:
    """One opening of the review page: the trial, then its jobs, report and markers at once."""

    async def get(kind: str, path: str, params: dict | None = None) -> None:
        started = time.perf_counter()
        try:
            response = await http.get(path, params=params)
            await response.aread()
        except httpx.HTTPError as exc:
            errors.append(f"{kind}: {type(exc).__name__}")
            return
        if response.status_code != 200:
            errors.append(f"{kind}: HTTP {response.status_code}")
            return
        samples[kind].append(time.perf_counter() - started)

    paths = _request_paths(trial_id)
    await get("trial", *paths["trial"])
    await asyncio.gather(*(get(kind, *paths[kind]) for kind in REQUESTS[1:]))


async def _load(bases: list[str], token: str, trial_id: int, clients: int, seconds: float, think_s: float):
    samples: dict[str, list[float]] = {kind: [] for kind in REQUESTS}
    errors: list[str] = []
    rng = np.random.default_rng(0)

    async def client(index: int, deadline: float) -> None:
        async with httpx.AsyncClient(base_url=bases[index % len(bases)], timeout=60,
                                     headers={"Authorization": f"Bearer {token}"}) as http:
            await asyncio.sleep(float(rng.uniform(0, think_s)))  # the pages were not all opened at once
            while time.monotonic() < deadline:
                await _page(http, trial_id, samples, errors)
                await asyncio.sleep(think_s)

    started = time.monotonic()
    await asyncio.gather(*(client(index, started + seconds) for index in range(clients)))
    return samples, errors, time.monotonic() - started


def _cpu_s(pid: int) -> float:
    """The process's CPU time so far (user + system), seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _cost(base: str, pid: int, token: str, trial_id: int, count: int) -> dict[str, float]:
    """Milliseconds of the API process's CPU per request of each kind, over ``count`` sequential requests."""
    costs = {}
    with httpx.Client(base_url=base, timeout=60, headers={"Authorization": f"Bearer {token}"}) as http:
        for kind, (path, params) in _request_paths(trial_id).items():
            for _ in range(_WARM_UP):
                http.get(path, params=params).raise_for_status()
            started = _cpu_s(pid)
            for _ in range(count):
                http.get(path, params=params).raise_for_status()
            costs[kind] = (_cpu_s(pid) - started) / count * 1e3
    return costs


def measure(configuration: str, workdir: Path, *, clients: int, seconds: float, think_s: float,
            postgres: str, redis: str, cost: int = 0) -> dict:
    """Run one configuration (``lab`` or ``embedded``); its samples (seconds), errors and elapsed time, or with
    ``cost`` (a number of requests) one process's CPU milliseconds per request of each kind."""
    from anatomocap.settings import Settings

    with (_postgres_database(postgres) if configuration == "lab" else nullcontext()) as database_url:
        settings = Settings(data_dir=workdir / "data", database_url=database_url or "",
                            broker_url=redis if configuration == "lab" else "")
        trial_id, admin, password = prepare_example(settings)
        environment = os.environ | {"ANATOMOCAP_DATA_DIR": str(settings.data_dir),
                                    "ANATOMOCAP_DATABASE_URL": settings.database_url,
                                    "ANATOMOCAP_BROKER_URL": settings.broker_url}
        count = 1 if cost or configuration != "lab" else 2
        with api_processes(count, environment) as (bases, processes):
            login = httpx.post(f"{bases[0]}/auth/token", data={"username": admin, "password": password})
            login.raise_for_status()
            token = login.json()["access_token"]
            if cost:
                return {"configuration": configuration,
                        "cost_ms": _cost(bases[0], processes[0].pid, token, trial_id, cost)}
            samples, errors, elapsed = asyncio.run(_load(bases, token, trial_id, clients, seconds, think_s))
    return {"configuration": configuration, "samples": samples, "errors": errors, "elapsed_s": elapsed,
            "processes": len(bases)}


def _row(name: str, values: list[float], elapsed_s: float) -> str:
    if not values:
        return f"| {name} | 0 | — | — | — | 0 |"
    ms = np.asarray(values) * 1e3
    return (f"| {name} | {len(ms):,} | {np.percentile(ms, 50):.1f} | {np.percentile(ms, 95):.1f} | "
            f"{np.percentile(ms, 99):.1f} | {len(ms) / elapsed_s:,.0f} |")


def report(runs: list[dict], args: argparse.Namespace, load: tuple[float, float, float]) -> str:
    """The Markdown section: the set-up, one table per configuration, the goal's verdicts."""
    lines = [
        "## The review page under load: the lab deployment and the embedded default",
        "",
        f"Produced by `python -m anatomocap.benchmarks.lab_load --clients {args.clients} --seconds {args.seconds:g} "
        f"--think-s {args.think_s:g}` on {today()}. Machine: {machine_description()}; load average "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start.",
        "",
        f"{args.clients} clients, each one open review page (its own connection): the trial, then its jobs (the "
        "status shown), the report and the markers as f32 (40 markers × 180 frames of the SIMULATED example) at "
        f"once, then {args.think_s:g} s (the page's polling interval) and again. **lab**: PostgreSQL 15 and Redis "
        "on this machine, two `uvicorn anatomocap.api.app:asgi_app` processes, the clients spread over both. "
        "**embedded**: one API process on the SQLite database and broker, as `anatomocap serve`. The clients run "
        "on the same 2 cores as the servers and the database. Latency is the full request as the client sees it.",
        "",
    ]
    for run in runs:
        every = [v for values in run["samples"].values() for v in values]
        lines += [f"**{run['configuration']}** ({run['processes']} API process{'es' if run['processes'] > 1 else ''})"
                  ":", "", "| request | count | p50 ms | p95 ms | p99 ms | req/s |", "|---|---|---|---|---|---|"]
        lines += [_row(kind, values, run["elapsed_s"]) for kind, values in run["samples"].items()]
        lines += [_row("all", every, run["elapsed_s"]), ""]
    for run in runs:
        worst = max((float(np.percentile(np.asarray(v) * 1e3, 95)), kind) for kind, v in run["samples"].items()
                    if kind != "markers f32" and v)
        verdict = "met" if worst[0] <= GOAL_MS and not run["errors"] else "missed"
        errors = f"{len(run['errors'])} errors" + (f" ({sorted(set(run['errors']))[:3]})" if run["errors"] else "")
        lines.append(f"- {run['configuration']}: the slowest p95 but the markers' is {worst[1]} at {worst[0]:.0f} ms, "
                     f"{errors}; goal p95 ≤ {GOAL_MS:.0f} ms and 0 errors: {verdict}.")
    return "\n".join(lines)


def cost_report(runs: list[dict], count: int) -> str:
    """The CPU cost table: one row per request kind, one column per configuration."""
    lines = [f"Server CPU per request, ms (one API process, {count} sequential requests of each kind):", "",
             "| request | " + " | ".join(run["configuration"] for run in runs) + " |",
             "|---|" + "---|" * len(runs)]
    lines += [f"| {kind} | " + " | ".join(f"{run['cost_ms'][kind]:.2f}" for run in runs) + " |"
              for kind in runs[0]["cost_ms"]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--think-s", type=float, default=1.5, help="pause between openings of the page")
    parser.add_argument("--postgres", default="postgresql://postgres@127.0.0.1:5432/postgres",
                        help="a PostgreSQL server's maintenance database (a new database is made beside it)")
    parser.add_argument("--redis", default="redis://127.0.0.1:6379/14")
    parser.add_argument("--only", choices=("lab", "embedded"), help="run one configuration")
    parser.add_argument("--record", action="store_true", help="rewrite this section of docs/benchmarks.md")
    parser.add_argument("--cost", type=int, default=0, metavar="N",
                        help="instead of the load: server CPU ms per request over N sequential requests of each")
    args = parser.parse_args(argv)
    if not 1 <= args.clients <= 500 or not 0 < args.seconds <= 600 or args.think_s < 0:
        raise SystemExit("--clients must be 1..500, --seconds 0..600 and --think-s ≥ 0")
    if not 0 <= args.cost <= 100_000 or args.cost and args.record:
        raise SystemExit("--cost must be 0..100000 requests and is not recorded (--record is for the load)")
    load = os.getloadavg()
    runs = []
    for configuration in [args.only] if args.only else ["lab", "embedded"]:
        with tempfile.TemporaryDirectory(prefix="lab-load-") as folder:
            runs.append(measure(configuration, Path(folder), clients=args.clients, seconds=args.seconds,
                                think_s=args.think_s, postgres=args.postgres, redis=args.redis, cost=args.cost))
    if args.cost:
        print(cost_report(runs, args.cost))
        return
    markdown = report(runs, args, load)
    print(markdown)
    if args.record:
        record_section("lab-load", markdown)


if __name__ == "__main__":
    main()
