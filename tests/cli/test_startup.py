"""Start-up cost of the ``anatomocap`` command: ``--help`` and ``triangulate`` load none of the heavy modules
(the web stack, the database, the queue, the deep-learning and plotting libraries), checked in a fresh
interpreter's ``sys.modules`` after the command ran."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app

#: Modules only the commands that need them may load (torch alone costs ~2 s to import; SciPy's optimisers,
#: which calibration fits use, 0.6 s; Rich, which typer formats help with unless told not to, ≈ 0.2 s; numba
#: and its llvmlite ≈ 1 s before the first kernel runs, which the kernels' ahead-of-time build spares
#: triangulate: core/triangulation/aot.py, built by scripts/_venv.sh).
HEAVY_MODULES = ("torch", "torchvision", "fastapi", "sqlalchemy", "celery", "matplotlib", "viser",
                 "onnxruntime", "opensim", "mediapipe", "uvicorn", "starlette", "kombu", "scipy.optimize", "rich",
                 "numba", "llvmlite")

_RUN_AND_LIST = """
import importlib, json, sys
if PRELOAD:
    importlib.import_module(PRELOAD)
from anatomocap.cli.main import app
try:
    app(sys.argv[1:], prog_name="anatomocap")
    code = 0
except SystemExit as exit:
    code = exit.code
heavy = sorted(name for name in json.loads(HEAVY) if name in sys.modules)
print("\\n" + json.dumps({"exit": code, "heavy": heavy}))
"""


def _heavy_loaded_by(*args, preload: str = "") -> list[str]:
    """The heavy modules (as listed) in a fresh interpreter's ``sys.modules`` after ``anatomocap ARGS``
    (after importing ``preload`` first, for the check of the check)."""
    script = (_RUN_AND_LIST.replace("json.loads(HEAVY)", repr(list(HEAVY_MODULES)))
              .replace("PRELOAD", repr(preload)))
    done = subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["exit"] == 0, done.stdout + done.stderr
    return result["heavy"]


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("startup-scene")
    result = CliRunner().invoke(app, ["simulate", "procedural", "-o", str(folder), "--seed", "1"],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return folder


def test_help_loads_no_heavy_module():
    assert _heavy_loaded_by("--help") == []
    assert _heavy_loaded_by("bench", "--help") == []


@pytest.mark.parametrize(("suffix", "method"), [(".trc", "strategic"), (".csv", "strategic"), (".trc", "temporal")])
def test_triangulate_loads_no_heavy_module(scene, tmp_path, suffix, method):
    output = tmp_path / f"markers{suffix}"
    assert _heavy_loaded_by("triangulate", scene / "calibration.toml", scene / "detections.npz", "-o", output,
                            "--report", tmp_path / "quality.json", "--method", method) == []
    assert output.stat().st_size > 0


def test_the_check_sees_a_heavy_module():
    """The check itself: a heavy module loaded before the command is reported."""
    assert _heavy_loaded_by("--help", preload="matplotlib.figure") == ["matplotlib"]


#: What the API process may not load: the deep-learning, video and plotting libraries belong to the workers
#: (torch and torchvision alone ≈ 4 s of the API's start).
WORKER_ONLY_MODULES = ("torch", "torchvision", "mediapipe", "onnxruntime", "opensim", "matplotlib", "viser")

_SERVE_AND_LIST = """
import json, sys
from pathlib import Path
import anatomocap.cli.serve
from anatomocap.api.app import create_app
from anatomocap.db.migrate import upgrade_database
from anatomocap.settings import Settings
from fastapi.testclient import TestClient
folder = Path(sys.argv[1])
settings = Settings(data_dir=folder, database_url=f"sqlite:///{folder / 'db.sqlite'}")
upgrade_database(settings.database_url)
with TestClient(create_app(settings)) as client:
    status = client.get("/api/v1/health").status_code
print("\\n" + json.dumps({"status": status, "loaded": sorted(n for n in MODULES if n in sys.modules)}))
"""


def test_the_api_starts_without_the_workers_libraries(tmp_path):
    """``anatomocap serve``'s API process (the module, the app, a request) loads none of the workers'
    libraries: a checkpoint's readers load with the first checkpoint registered."""
    script = _SERVE_AND_LIST.replace("MODULES", repr(WORKER_ONLY_MODULES))
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result == {"status": 200, "loaded": []}
