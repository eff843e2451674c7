"""Logins under attack (issue 16, finding 3): ``/health`` latency while 64 wrong logins arrive 32 at a time.

The API runs as the lab deployment runs it (uvicorn on ``anatomocap.api.app:asgi_app``, a child process on a
fresh SQLite data folder) at the deployment's default argon2 cost (m = 64 MiB, t = 3, p = 4) and login limits.
One client asks for ``/health`` every 20 ms; meanwhile an attacker sends 64 wrong logins (to an account that
does not exist, which costs a full verification all the same) in two bursts of 32 concurrent requests. It
prints the health latencies (p50, p95, max), how the logins were answered (401 verified, 429 refused before
hashing) and the API process's peak resident memory above its baseline.

    python -m anatomocap.benchmarks.login_attack [--record]

:func:`attack` is what the regression test (tests/api/test_login_throttle.py) runs against its own server.
"""

from __future__ import annotations

import argparse
import os
import statistics
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import httpx

from anatomocap.benchmarks.memory import PeakRss

GOAL_P95_MS = 100.0


@dataclass(frozen=True)
class Attack:
    """What the attack saw: ``/health`` latencies (seconds, in order) and the logins' answers."""

    health_s: list[float]
    statuses: list[int]
    retry_after_ok: bool

    @property
    def health_p95_s(self) -> float:
        return statistics.quantiles(self.health_s, n=20)[-1]


def attack(base_url: str, logins: int = 64, at_once: int = 32, probe_every_s: float = 0.02) -> Attack:
    """Probe ``base_url``'s ``/health`` (``base_url`` ends in ``/api/v1``) while ``logins`` wrong logins
    arrive ``at_once`` at a time; every 429 must carry a whole-seconds ``Retry-After``."""
    health_s: list[float] = []
    done = threading.Event()
    with (httpx.Client(base_url=base_url, timeout=60) as http,
          httpx.Client(base_url=base_url, timeout=60, limits=httpx.Limits(max_connections=at_once * 2)) as bad):

        def probe_health() -> None:
            while not done.is_set():
                start = time.perf_counter()
                http.get("/health").raise_for_status()
                health_s.append(time.perf_counter() - start)
                time.sleep(probe_every_s)

        def wrong_login(index: int) -> httpx.Response:
            return bad.post("/auth/token", data={"username": "target", "password": f"wrong {index}"})

        prober = threading.Thread(target=probe_health)
        prober.start()
        answers: list[httpx.Response] = []
        try:
            with ThreadPoolExecutor(at_once) as pool:
                for burst in range(0, logins, at_once):
                    answers += pool.map(wrong_login, range(burst, min(burst + at_once, logins)))
            time.sleep(0.5)
        finally:
            done.set()
            prober.join()
    retry_after_ok = all(a.headers.get("retry-after", "").isdigit() for a in answers if a.status_code == 429)
    return Attack(health_s, [a.status_code for a in answers], retry_after_ok)


def measure(workdir: Path) -> dict:
    """The API in a child process at the default costs, attacked; figures for the record."""
    import socket
    import subprocess
    import sys

    from anatomocap.db.migrate import upgrade_database
    from anatomocap.settings import Settings

    settings = Settings(data_dir=workdir / "data")
    upgrade_database(settings.database_url)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ANATOMOCAP_ARGON2_", "ANATOMOCAP_LOGIN_"))}
    server = subprocess.Popen([sys.executable, "-m", "uvicorn", "--factory", "anatomocap.api.app:asgi_app",
                               "--no-server-header", "--no-proxy-headers", "--host", "127.0.0.1",
                                  "--port", str(port), "--log-level", "warning"],
                              env=env | {"ANATOMOCAP_DATA_DIR": str(settings.data_dir)})
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                if httpx.get(f"{base}/health", timeout=5).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline or server.poll() is not None:
                raise SystemExit("the API did not start")
            time.sleep(0.2)
        time.sleep(0.5)
        with PeakRss(server.pid) as memory:
            result = attack(base)
    finally:
        server.terminate()
        server.wait(timeout=30)
    return {"attack": result, "baseline_mib": memory.baseline_mib, "peak_above_mib": memory.above_baseline_mib,
            "settings": settings}


def main(argv: list[str] | None = None) -> None:
    import tempfile

    from anatomocap.benchmarks.record import machine_description, record_section, today

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="rewrite this section of docs/benchmarks.md")
    args = parser.parse_args(argv)
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="login-attack-") as tmp:
        figures = measure(Path(tmp))
    result: Attack = figures["attack"]
    settings = figures["settings"]
    health_ms = [s * 1e3 for s in result.health_s]
    p95_ms = result.health_p95_s * 1e3
    verdict = "met" if p95_ms < GOAL_P95_MS else "missed"
    lines = [
        "## Logins under attack: /health while 64 wrong logins arrive 32 at a time",
        "",
        f"Produced by `python -m anatomocap.benchmarks.login_attack` on {today()}. Machine: "
        f"{machine_description()}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start (the "
        "machine is shared).",
        "",
        f"The API as the lab deployment runs it (one uvicorn process, SQLite) at the default argon2 cost (m = "
        f"{settings.argon2_memory_kib // 1024} MiB, t = {settings.argon2_time_cost}, p = "
        f"{settings.argon2_parallelism}; {settings.login_hash_concurrency} verifications at once) and login "
        f"limits ({settings.login_pair_attempts} per account and address, {settings.login_address_attempts} "
        "per address "
        f"in {settings.login_window_s:g} s). `/health` asked every 20 ms by one client; two bursts of 32 "
        "concurrent wrong logins to one account.",
        "",
        f"- `/health`: {len(health_ms)} requests, p50 {statistics.median(health_ms):.1f} ms, p95 {p95_ms:.1f} ms, "
        f"max {max(health_ms):.1f} ms (goal: p95 < {GOAL_P95_MS:.0f} ms: {verdict})",
        f"- logins: {result.statuses.count(401)} verified (401), {result.statuses.count(429)} refused before "
        f"hashing (429, Retry-After on each: {result.retry_after_ok}), other statuses: "
        f"{sorted(set(result.statuses) - {401, 429}) or 'none'}",
        f"- API process resident memory: baseline {figures['baseline_mib']:.0f} MiB, peak "
        f"{figures['peak_above_mib']:+.0f} MiB above it during the attack",
    ]
    print("\n".join(lines))
    if args.record:
        record_section("login-attack", "\n".join(lines))


if __name__ == "__main__":
    main()
