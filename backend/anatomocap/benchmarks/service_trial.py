"""The real four-camera pose2sim demo trial (4 × 100 frames of video) through the embedded service, from
the ``process`` request to ``succeeded``.

Each run creates a lab manager (``anatomocap users create``) in a fresh data folder, starts
``anatomocap serve --no-example`` (API and one worker, SQLite database and broker) on it and waits until the
worker is ready, creates the subject, session, rig and active calibration, uploads the four videos, then
times ``POST /trials/{id}/process`` (MediaPipe detection, strategic triangulation, joint centres, report,
export) to the job's end as a client sees it, polling ``GET /jobs/{id}`` every 50 ms, with the job's own
per-stage timings. The baseline, measured in the same run, is another checkout's code (``--baseline-source
DIR``: its ``backend/`` and ``workers/`` first on the service's ``PYTHONPATH``, e.g. the main branch before a
change), or run by another interpreter (``--baseline-python PATH``: a virtual environment with the libraries
before a change, e.g. another MediaPipe), or both; else this code with the embedded broker polled once a second
(kombu's default, as before ``broker_polling_interval_s``).

    python -m anatomocap.benchmarks.service_trial [--repeats 1] [--baseline-source DIR] [--baseline-python PATH]
                                                  [--record]
    python -m anatomocap.benchmarks.service_trial --seconds 60 [--record]   (#31: the demo looped to a minute,
        every stage with kinematics, from the first upload to the joint angles)
    (also run by `anatomocap bench detection`)
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from anatomocap.benchmarks.accuracy import shared_data_dir
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.settings import Settings

CAMERAS = ("cam_01", "cam_02", "cam_03", "cam_04")
PASSWORD = "a benchmark's password"
#: What the Celery worker logs once it consumes (its hostname is ``anatomocap@%h``).
WORKER_READY = " ready."
#: kombu's polling interval before the setting existed, for the baseline; and the setting's default.
BASELINE_POLLING_S = 1.0
POLLING_S = Settings.model_fields["broker_polling_interval_s"].default


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _healthy(base_url: str) -> bool:
    try:
        return httpx.get(f"{base_url}/api/v1/health", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


def _wait_ready(base_url: str, server: subprocess.Popen, log: Path) -> None:
    """Until the API answers and the worker has said it is ready (Celery's "… ready." line in the log):
    the timed request must not wait for the worker's start-up."""
    deadline = time.monotonic() + 300
    while not (_healthy(base_url) and WORKER_READY in log.read_text(errors="replace")):
        if server.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"the service did not start:\n{log.read_text()[-3000:]}")
        time.sleep(0.2)


def _created(response: httpx.Response) -> dict:
    if response.status_code not in (200, 201, 202):
        raise SystemExit(f"{response.request.method} {response.request.url}: {response.status_code} "
                         f"{response.text[:500]}")
    return response.json()


def _prepare_trial(http: httpx.Client, demo: Path, videos: Path | None = None) -> int:
    """Subject (the demo's 1.72 m, 70 kg), session, rig, active calibration and a trial with the four videos
    (the demo's, or those of ``videos``, named like them); the trial's id."""
    subject = _created(http.post("/subjects", json={"code": "BENCH-1", "height_m": 1.72, "mass_kg": 70.0}))
    session = _created(http.post("/sessions", json={"subject_id": subject["id"], "date": "2024-06-01"}))
    rig = _created(http.post("/rigs", json={"name": "pose2sim demo", "cameras": list(CAMERAS)}))
    calibration = demo / "calibration" / "Calib_qualisys.toml"
    uploaded = _created(http.post("/calibrations", data={"rig_id": str(rig["id"])},
                                  files={"file": (calibration.name, calibration.read_bytes(), "application/toml")}))
    _created(http.post(f"/calibrations/{uploaded['id']}/activate"))
    trial = _created(http.post("/trials", json={"session_id": session["id"], "rig_id": rig["id"],
                                                "kind": "dynamic", "name": "pose2sim demo"}))
    for camera, video in zip(CAMERAS, sorted((videos or demo / "videos").glob("cam0*.mp4")), strict=True):
        _created(http.put(f"/trials/{trial['id']}/videos/{camera}", content=video.read_bytes(),
                          headers={"Content-Type": "video/mp4"}))
    return trial["id"]


def process_trial(demo: Path, polling_s: float, source: Path | None = None, python: Path | None = None, *,
                  videos: Path | None = None, stages: list[str] | None = None) -> dict:
    """One fresh service (of the code in checkout ``source``, else this one; run by the interpreter ``python``,
    else this one), one trial (the demo's videos, or those in ``videos``) processed with ``stages`` (default:
    the request's default); wall seconds from the request to the job's end (``wall_s``), from the first
    video's upload to it (``upload_to_end_s``), its stages."""
    with tempfile.TemporaryDirectory(prefix="anatomocap-bench-service-") as scratch:
        folder = Path(scratch)
        env = dict(os.environ, ANATOMOCAP_DATA_DIR=str(folder / "data"),
                   ANATOMOCAP_BROKER_POLLING_INTERVAL_S=str(polling_s))
        if source is not None:
            env["PYTHONPATH"] = os.pathsep.join([str(source / "backend"), str(source / "workers"),
                                                 env.get("PYTHONPATH", "")])
        cli = [str(python or sys.executable), "-m", "anatomocap.cli"]
        subprocess.run([*cli, "users", "create", "bench", "--role", "lab_manager", "--lab", "bench lab"],
                       input=PASSWORD + "\n", text=True, env=env, check=True, capture_output=True)
        port = _free_port()
        base_url = f"http://127.0.0.1:{port}"
        log = folder / "serve.log"
        with log.open("wb") as out:
            server = subprocess.Popen([*cli, "serve", "--no-example", "--port", str(port),
                                       "--viewer-port", str(_free_port())], env=env, stdout=out,
                                      stderr=subprocess.STDOUT, start_new_session=True)
        try:
            _wait_ready(base_url, server, log)
            token = _created(httpx.post(f"{base_url}/api/v1/auth/token",
                                        data={"username": "bench", "password": PASSWORD}))["access_token"]
            with httpx.Client(base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {token}"},
                              timeout=120) as http:
                uploading = time.perf_counter()
                trial_id = _prepare_trial(http, demo, videos)
                started = time.perf_counter()
                job = _created(http.post(f"/trials/{trial_id}/process",
                                         json={} if stages is None else {"stages": stages}))
                while job["status"] in ("queued", "running"):
                    time.sleep(0.05)
                    job = http.get(f"/jobs/{job['id']}").json()
                wall_s = time.perf_counter() - started
                upload_to_end_s = time.perf_counter() - uploading
        finally:
            os.killpg(server.pid, signal.SIGTERM)
            try:
                server.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
    if job["status"] != "succeeded":
        raise SystemExit(f"the job ended {job['status']}: {job.get('problem')}")
    return {"wall_s": wall_s, "upload_to_end_s": upload_to_end_s, "timings": job["timings"], "stages": job["stages"]}


def _best(runs: list[dict]) -> dict:
    return min(runs, key=lambda run: run["wall_s"])


def _mediapipe_version(python: Path | None) -> str:
    """The MediaPipe that interpreter (else this one) imports."""
    return subprocess.run([str(python or sys.executable), "-c", "import importlib.metadata as m; "
                           "print(m.version('mediapipe'))"], capture_output=True, text=True).stdout.strip() or "none"


def _describe(source: Path | None, python: Path | None) -> str:
    if source is None and python is None:
        return f"this code with the embedded broker polled once a second ({BASELINE_POLLING_S:g} s, kombu's default)"
    code = "this code"
    if source is not None:
        commit = subprocess.run(["git", "-C", str(source), "log", "-1", "--format=%h %s"], capture_output=True,
                                text=True).stdout.strip()
        code = f"the code of {source} (commit {commit[:60] or 'unknown'})"
    interpreter = f", run by {python}" if python is not None else ""
    return f"{code}{interpreter} (MediaPipe {_mediapipe_version(python)}), same settings"


def section(currents: list[dict], baselines: list[dict], load: tuple[float, float, float],
            load_after: tuple[float, float, float], baseline_source: Path | None,
            baseline_python: Path | None = None) -> str:
    current, baseline, repeats = _best(currents), _best(baselines), len(currents)
    pairs = ", ".join(f"{b['wall_s']:.1f} / {c['wall_s']:.1f} s" for b, c in zip(baselines, currents, strict=True))
    stages = current["stages"]
    rows = "\n".join(f"| {stage} | {baseline['timings'].get(stage, float('nan')):.2f} | "
                     f"{current['timings'].get(stage, float('nan')):.2f} |" for stage in stages)
    return f"""## The demo trial through the embedded service

Produced by `python -m anatomocap.benchmarks.service_trial --record` on {today()}.
Machine: {machine_description()}; load average {' '.join(f'{v:.2f}' for v in load)} at the start,
{' '.join(f'{v:.2f}' for v in load_after)} at the end (the machine is shared; the best of {repeats} run(s) of
each, baseline and current alternating; the lead may re-record on a quiet machine).

The real pose2sim demo trial (4 cameras × 100 frames, MediaPipe Pose) uploaded as videos to
`anatomocap serve --no-example` (SQLite database and broker, one worker), processed with the defaults;
wall time from `POST /trials/{{id}}/process` to the job's `succeeded`, as the client sees it:

- now (MediaPipe {_mediapipe_version(None)}, detection in a process per core, stages run on in the worker, broker
  polled every {POLLING_S:g} s): **{current['wall_s']:.1f} s**
- baseline in the same run, {_describe(baseline_source, baseline_python)}: {baseline['wall_s']:.1f} s
- every run, baseline / now, in the order run: {pairs}
- goal: ≤ 10 s on 2 cores.

| stage (job timings, s) | baseline | now |
|---|---|---|
{rows}

The stage timings are the workers' compute and store times; the rest of the wall time is the hand-offs
between stages and the client's 50 ms polling of the job.
"""


def run(record: bool, repeats: int = 1, baseline_source: Path | None = None,
        baseline_python: Path | None = None) -> None:
    """Time the demo trial with the baseline and the current code, alternating, print (and record) the
    section."""
    demo = shared_data_dir() / "video" / "pose2sim-demo"
    if not (demo / "videos").is_dir():
        raise SystemExit(f"the pose2sim demo trial is not at {demo} (set ANATOMOCAP_SHARED_DATA)")
    if baseline_source is not None and not (baseline_source / "backend" / "anatomocap").is_dir():
        raise SystemExit(f"{baseline_source} is not a checkout of anatomocap (no backend/anatomocap)")
    if baseline_python is not None and not os.access(baseline_python, os.X_OK):
        raise SystemExit(f"{baseline_python} is not an interpreter this user can run")
    load = os.getloadavg()
    baselines, currents = [], []
    same_code = baseline_source is None and baseline_python is None
    for _ in range(repeats):
        baselines.append(process_trial(demo, BASELINE_POLLING_S if same_code else POLLING_S, baseline_source,
                                       baseline_python))
        currents.append(process_trial(demo, POLLING_S))
        print(f"baseline {baselines[-1]['wall_s']:.2f} s, now {currents[-1]['wall_s']:.2f} s "
              f"(load {os.getloadavg()[0]:.2f})", flush=True)
    text = section(currents, baselines, load, os.getloadavg(), baseline_source, baseline_python)
    print(text)
    if record:
        record_section("service-trial", text)


def long_trial(seconds: float, record: bool, scratch: Path) -> str:
    """The demo looped to ``seconds`` (``benchmarks.whole_trial.looped_trial``) through the service with every
    stage, kinematics included: upload-to-angles time and the job's stage timings."""
    from anatomocap.benchmarks.whole_trial import looped_trial
    from anatomocap.services.stages.registry import STAGES

    demo = shared_data_dir() / "video" / "pose2sim-demo"
    folder = looped_trial(seconds, scratch)
    load = os.getloadavg()
    run = process_trial(demo, POLLING_S, videos=folder / "videos", stages=list(STAGES))
    load_after = os.getloadavg()
    rows = "\n".join(f"| {stage} | {run['timings'].get(stage, float('nan')):.1f} |" for stage in run["stages"])
    text = f"""## A {seconds:g} s trial through the embedded service, upload to joint angles (#31)

`python -m anatomocap.benchmarks.service_trial --seconds {seconds:g} --record` on {today()}, {machine_description()};
load average {' '.join(f'{v:.2f}' for v in load)} at the start, {' '.join(f'{v:.2f}' for v in load_after)} at the
end (a machine shared with other engineers). The pose2sim demo's four cameras looped to {seconds:g} s at 60 fps
(the packets copied, `benchmarks/whole_trial.py`), uploaded to `anatomocap serve --no-example` (SQLite database
and broker, one worker) and processed with every stage ({', '.join(run['stages'])}) and the defaults; the
subject 1.72 m, 70 kg, no static trial (the model is scaled from the trial itself).

- from the first video's upload to the job's `succeeded` (joint angles stored): **{run['upload_to_end_s']:.1f} s**
  ({run['upload_to_end_s'] / seconds:.2f} × real time); of it, from `POST /trials/{{id}}/process`:
  {run['wall_s']:.1f} s.

| stage (job timings, s) | now |
|---|---|
{rows}
"""
    print(text)
    if record:
        record_section("service-long-trial", text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="runs of each configuration; the best counts")
    parser.add_argument("--baseline-source", type=Path, help="a checkout whose code is the baseline (e.g. the "
                        "main branch); default: this code with the broker polled once a second")
    parser.add_argument("--baseline-python", type=Path, help="the interpreter the baseline runs with (e.g. a "
                        "virtual environment with the libraries before a change)")
    parser.add_argument("--seconds", type=float, help="instead: the demo looped to this length, every stage "
                        "(kinematics included), upload to joint angles")
    parser.add_argument("--scratch", type=Path, help="where the looped trial is written (default: "
                        "benchmarks.whole_trial's)")
    parser.add_argument("--record", action="store_true", help="write the figures into docs/benchmarks.md")
    args = parser.parse_args()
    if args.seconds is not None:
        from anatomocap.benchmarks.whole_trial import DEFAULT_SCRATCH

        long_trial(args.seconds, args.record, args.scratch or DEFAULT_SCRATCH)
    else:
        run(args.record, args.repeats, args.baseline_source, args.baseline_python)


if __name__ == "__main__":
    main()
