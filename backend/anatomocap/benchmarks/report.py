"""Time to build a session report's PDF (``GET /sessions/{id}/report.pdf``) for a session of six walking
trials (not a test).

Set-up, in a fresh data folder (SQLite database, the API in process through FastAPI's test client, jobs run
inline): a lab manager, a subject and the small SIMULATED scene the API tests use (procedural subject, 4
cameras, 180 frames at 50 fps); an earlier visit (a static and a walking trial) marked as the lab's reference
group, and the measured visit: a static trial and ``--walks`` walking trials, each processed with the report
and kinematics stages (the same detections each time: the numbers, not the timing, are degenerate). Then it
times, ``--repeats`` times each, the JSON report, the PDF, and the PDF compared with the earlier visit, as a
client sees them (request to last byte), and ``io.report_pdf.report_pdf`` alone on the same document. Prints the
figures with the load average; ``--record`` writes them into docs/benchmarks.md (section ``session-report``);
``--pages DIR`` writes the compared report (JSON, PDF, and its pages as PNG: the same drawing through Agg) to
look at.

    python -m anatomocap.benchmarks.report [--walks 6] [--repeats 5] [--pages docs/images] [--record]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
import warnings
from pathlib import Path

from anatomocap.api.app import create_app
from anatomocap.benchmarks.record import machine_description, record_section, today
from anatomocap.db.enums import JobStatus, Role
from anatomocap.db.migrate import upgrade_database
from anatomocap.io.report_pdf import report_page_images, report_pdf
from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from, write_scene
from anatomocap.services import labs, users
from anatomocap.services.runner import run_inline
from anatomocap.settings import Settings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient

PASSWORD = "a benchmark's password"
API = "/api/v1"


class _Lab:
    """The API as the lab manager, and the scene's files to upload."""

    def __init__(self, app, client: TestClient, scene_dir: Path) -> None:
        self.app, self.client = app, client
        scene = simulate_scene_from(PROCEDURAL, n_cameras=4, seed=3)
        self.files = write_scene(scene, scene_dir, {"source": PROCEDURAL, "cameras": 4, "seed": 3})
        self.cameras = list(scene.rig.names)
        token = client.post(f"{API}/auth/token", data={"username": "manager", "password": PASSWORD})
        self.headers = {"Authorization": f"Bearer {token.json()['access_token']}"}

    def call(self, method: str, path: str, status: int = 200, **kwargs):
        response = self.client.request(method, f"{API}{path}", headers=self.headers | kwargs.pop("headers", {}),
                                       **kwargs)
        if response.status_code != status:
            raise RuntimeError(f"{method} {path}: {response.status_code} {response.text[:500]}")
        return response

    def trial(self, session_id: int, rig_id: int, kind: str, stages: list[str]) -> int:
        trial = self.call("POST", "/trials", 201, json={"session_id": session_id, "rig_id": rig_id, "kind": kind,
                                                        "name": kind}).json()
        self.call("PUT", f"/trials/{trial['id']}/detections", content=self.files.detections.read_bytes(),
                  headers={"Content-Type": "application/octet-stream"})
        job = self.call("POST", f"/trials/{trial['id']}/process", 202, json={"stages": stages}).json()
        finished = run_inline(self.app.state.database, self.app.state.storage, job["id"])
        if finished.status is not JobStatus.succeeded:
            raise RuntimeError(f"trial {trial['id']}: {finished.problem}")
        return trial["id"]


def _prepare(lab: _Lab, walks: int) -> tuple[int, int]:
    """The earlier visit (reference group) and the measured one; returns their session ids."""
    subject = lab.call("POST", "/subjects", 201, json={"code": "BENCH01", "height_m": 1.7, "mass_kg": 65.0,
                                                       "birth_year": 1980}).json()
    rig = lab.call("POST", "/rigs", 201, json={"name": "ring", "cameras": lab.cameras}).json()
    calibration = lab.call("POST", "/calibrations", 201, data={"rig_id": str(rig["id"])}, files={
        "file": ("calib.toml", lab.files.calibration.read_bytes(), "application/toml")}).json()
    lab.call("POST", f"/calibrations/{calibration['id']}/activate")
    sessions = []
    for date, n_walks in (("2024-03-04", 1), ("2024-09-10", walks)):
        session = lab.call("POST", "/sessions", 201, json={"subject_id": subject["id"], "date": date,
                                                          "condition": "SIMULATED benchmark"}).json()
        lab.trial(session["id"], rig["id"], "static", ["triangulate"])
        for _ in range(n_walks):
            lab.trial(session["id"], rig["id"], "dynamic", ["report", "kinematics"])
        sessions.append(session["id"])
    lab.call("PUT", f"/sessions/{sessions[0]}/reference", json={"in_reference_group": True})
    return sessions[0], sessions[1]


def _timed(repeats: int, action) -> list[float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return times


def _figure(times: list[float]) -> str:
    return f"median {1000 * statistics.median(times):.0f} ms (min {1000 * min(times):.0f}, max {1000 * max(times):.0f})"


def run(walks: int = 6, repeats: int = 5, pages: Path | None = None, record: bool = False) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        settings = Settings(data_dir=Path(folder) / "data")
        upgrade_database(settings.database_url)
        app = create_app(settings)
        with app.state.database.sessions() as db:
            lab_id = labs.create_lab(db, None, "Benchmark lab").id
            users.create_user(db, app.state.passwords, None, username="manager", password=PASSWORD,
                              role=Role.lab_manager, lab_id=lab_id)
        with TestClient(app) as client:
            lab = _Lab(app, client, Path(folder) / "scene")
            start = time.perf_counter()
            earlier, measured = _prepare(lab, walks)
            setup_s = time.perf_counter() - start
            path = f"/sessions/{measured}/report"
            compare = {"compare_to": earlier}
            figures = {
                "json": _timed(repeats, lambda: lab.call("GET", path)),
                "pdf": _timed(repeats, lambda: lab.call("GET", f"{path}.pdf")),
                "pdf_compared": _timed(repeats, lambda: lab.call("GET", f"{path}.pdf", params=compare)),
            }
            document = lab.call("GET", path, params=compare).json()
            figures["render_only"] = _timed(repeats, lambda: report_pdf(document))
            pdf = lab.call("GET", f"{path}.pdf", params=compare).content
        app.state.database.dispose()
    load = os.getloadavg()
    lines = [f"{name}: {_figure(times)}" for name, times in figures.items()]
    print(f"session of {walks} walking trials and a static trial; set-up (processing) {setup_s:.0f} s; "
          f"PDF {len(pdf) / 1024:.0f} KiB")
    print("\n".join(lines))
    print(f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    if pages is not None:
        pages.mkdir(parents=True, exist_ok=True)
        (pages / "session-report.pdf").write_bytes(pdf)
        (pages / "session-report.json").write_text(json.dumps(document, indent=1), encoding="utf-8")
        for number, image in enumerate(report_page_images(document), start=1):
            (pages / f"session-report-page-{number}.png").write_bytes(image)
        print(f"PDF and pages written to {pages}")
    if record:
        record_section("session-report", _section(walks, repeats, figures, load, len(pdf)))
    return {"figures": figures, "load": load}


def _section(walks: int, repeats: int, figures: dict[str, list[float]], load: tuple[float, float, float],
             pdf_bytes: int) -> str:
    rows = {"json": "JSON report (`GET …/report`)", "pdf": "PDF (`GET …/report.pdf`)",
            "pdf_compared": "PDF compared with the earlier visit (`?compare_to=`)",
            "render_only": "rendering alone (`io.report_pdf.report_pdf`, compared)"}
    table = "\n".join(f"| {rows[name]} | {1000 * statistics.median(times):.0f} | {1000 * min(times):.0f} | "
                      f"{1000 * max(times):.0f} |" for name, times in figures.items())
    return (f"## Session report: building the PDF of a session of {walks} walking trials\n\n"
            f"`python -m anatomocap.benchmarks.report --walks {walks} --repeats {repeats} --record` on {today()}, "
            f"{machine_description()}, load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} (a machine shared "
            "with other engineers: the times are upper bounds). Embedded database (SQLite), the API in process "
            "(FastAPI's test client), request to last byte. The session: a static trial and "
            f"{walks} walking trials of the SIMULATED procedural scene (4 cameras, 180 frames at 50 fps), each "
            "with kinematics; the earlier visit (one walk) is the lab's reference group. The PDF: A4, "
            f"{pdf_bytes / 1024:.0f} KiB compared.\n\n"
            "| what | median (ms) | min (ms) | max (ms) |\n|---|---|---|---|\n" + table + "\n\n"
            "Most of the PDF's time is matplotlib drawing the pages; the service's part (finding each trial's "
            "latest kinematics, reading its gait.json, summary and trial report, pooling) is the JSON row.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walks", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--pages", type=Path, default=None,
                        help="Write the compared report (JSON, PDF, pages as PNG) here.")
    parser.add_argument("--record", action="store_true")
    args = parser.parse_args()
    run(args.walks, args.repeats, args.pages, args.record)


if __name__ == "__main__":
    main()
