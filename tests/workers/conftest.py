"""Worker fixtures: the API test world (each test on SQLite with the SQLite broker, and on PostgreSQL with
Redis), fast job timing, real Celery worker processes, and a scene long enough to kill a worker in."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from anatomocap.core.detections import Detections
from anatomocap.io.calibration_toml import write_calibration_toml
from anatomocap.io.detections_npz import write_detections
from anatomocap.pipeline.simulate import PROCEDURAL, SceneFiles, simulate_scene_from
from anatomocap.settings import Settings
from tests.api import conftest as api
from tests.api.trial_files import Scene
from tests.processes import FAST_JOBS, Worker, redis_database_url

backend = api.backend
database_url = api.database_url
postgres_server = api.postgres_server
postgres_template = api.postgres_template
sqlite_template = api.sqlite_template
app = api.app
client = api.client
world = api.world
scene = api.scene
storage = api.storage

#: Frames of the long scene: the procedural walk's 180 video frames repeated, 18,000 in all, so that its
#: triangulation outlasts the tests' stops (a 1 s soft time limit among them) with margin: on a 2-core AMD
#: EPYC with the ahead-of-time build, 18,000 frames take 4.6 s with the worker's two threads in chunks of 5
#: frames (6.0 s on one thread, same minute), where 10,800 took 1.8-1.9 s on two threads (3,600 frames once
#: let a job finish within the limit).
LONG_REPEATS = 100


@pytest.fixture
def broker_url(backend: str, request: pytest.FixtureRequest) -> Iterator[str | None]:
    """None (the embedded SQLite broker) with SQLite, a flushed Redis database with PostgreSQL."""
    if backend == "sqlite":
        yield None
        return
    yield from redis_database_url()


@pytest.fixture
def settings(tmp_path: Path, database_url: str, broker_url: str | None) -> Settings:
    overrides = dict(FAST_JOBS, **({"broker_url": broker_url} if broker_url else {}))
    return api.make_settings(tmp_path / "data", database_url, **overrides)


@pytest.fixture
def start_worker(settings: Settings, tmp_path: Path) -> Iterator[Callable[[], Worker]]:
    """Starts a worker (``start_worker()``); all are killed at the end of the test (a graceful stop costs
    seconds, and is tested with ``anatomocap serve``), and their output is printed (pytest shows it when
    the test failed)."""
    started: list[Worker] = []

    def start() -> Worker:
        worker = Worker(settings, tmp_path / f"worker-{len(started)}.log").start()
        started.append(worker)
        return worker

    yield start
    for worker in started:
        if worker.alive:
            worker.kill()
        print(f"--- {worker.log.name} ---\n{worker.output()[-8000:]}")


@pytest.fixture(scope="session")
def long_scene(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """8 cameras and ``180 × LONG_REPEATS`` frames (the walk repeated): triangulation takes seconds, long
    enough to kill, cancel or time out the worker doing it. No ground truth (none is needed)."""
    folder = tmp_path_factory.mktemp("long-scene")
    simulated = simulate_scene_from(PROCEDURAL, n_cameras=8, seed=5)
    short = simulated.detections
    long = Detections(
        np.concatenate([short.keypoints] * LONG_REPEATS, axis=1),
        short.camera_names,
        short.keypoint_names,
        short.frame_rate,
        short.metadata,
    )
    write_calibration_toml(simulated.rig, folder / "calibration.toml", metadata={"simulated": True})
    write_detections(long, folder / "detections.npz")
    files = SceneFiles(
        folder / "calibration.toml", folder / "detections.npz", folder / "none.trc", folder / "none.json"
    )
    return Scene(simulated.rig, files, long.n_frames)
