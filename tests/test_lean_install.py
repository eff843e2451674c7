"""The lean default install (issue #34, finding 8): no PyTorch unless the ``torch`` extra is installed, the
default path (MediaPipe → triangulation → OpenCap's ONNX augmenter → joint centres, the API and the worker)
running without it, and what needs it saying which extra to install."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app as cli

ROOT = Path(__file__).parents[1]

#: A ``sitecustomize`` that makes torch and torchvision absent in every Python process started with it on the
#: path (``importlib.util.find_spec`` answers None, ``import`` raises ModuleNotFoundError, and ``sys.modules``
#: has no such key), the detection processes included: an install without the extra, in the test environment
#: that has it. Every finder is wrapped to find nothing of theirs; ``sys.modules['torch'] = None`` was not
#: absence — SciPy's array-API check reads ``sys.modules['torch'].Tensor`` whenever the key exists, so SciPy's
#: statistics failed to import where a real install without torch imports them.
_NO_TORCH = """import sys


class _WithoutTorch:
    def __init__(self, finder):
        self._finder = finder

    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in ("torch", "torchvision"):
            return None
        return self._finder.find_spec(name, path, target)

    def __getattr__(self, attribute):
        return getattr(self._finder, attribute)


sys.meta_path[:] = [_WithoutTorch(finder) for finder in sys.meta_path]
"""

#: The default path in one process without torch: the API app, the worker's tasks, then `anatomocap process`
#: on the real four-camera demo up to the joint centres.
_DEFAULT_PATH = """
import importlib.util, sys
assert importlib.util.find_spec("torch") is None
from anatomocap.api.app import create_app
from anatomocap.settings import Settings
create_app(Settings(data_dir=sys.argv[2]))
import anatomocap_workers.tasks
from anatomocap.cli.main import app
demo = sys.argv[1]
app(["process", demo, "-o", sys.argv[3], "--height-m", "1.72", "--mass-kg", "70",
     "--calibration", demo + "/calibration/Calib_qualisys.toml"], standalone_mode=False)
"""


def _requirement_name(requirement: str) -> str:
    return re.split(r"[\[<>=!~; ]", requirement, maxsplit=1)[0].lower()


def test_finding_8_the_default_install_has_no_torch():
    """The default dependencies bring no torch, torchvision, triton or NVIDIA package (5.3 GB of the 6.8 GB
    install); the ``torch`` extra pins the builds; ``scripts/serve`` asks for no extra, the test scripts for
    the one their tests need."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    default = {_requirement_name(r) for r in project["dependencies"]}
    assert not {name for name in default if name in {"torch", "torchvision", "triton"} or name.startswith("nvidia")}
    assert {_requirement_name(r) for r in project["optional-dependencies"]["torch"]} == {"torch", "torchvision"}
    assert "ANATOMOCAP_EXTRAS" not in (ROOT / "scripts/serve").read_text()
    for script in ("scripts/test", "scripts/test-frontend"):
        assert "ANATOMOCAP_EXTRAS=dev,torch" in (ROOT / script).read_text()


@pytest.mark.realdata
@pytest.mark.slow
def test_finding_8_the_default_path_runs_without_torch(shared_data, tmp_path):
    """The API, the worker's tasks and the whole file pipeline on the real demo videos run in an install
    without torch (its absence simulated for this process and the detection processes it starts)."""
    blocker = tmp_path / "no-torch"
    blocker.mkdir()
    (blocker / "sitecustomize.py").write_text(_NO_TORCH)
    environment = {**os.environ, "MPLBACKEND": "Agg",
                   "PYTHONPATH": os.pathsep.join(filter(None, [str(blocker), os.environ.get("PYTHONPATH")]))}
    output = tmp_path / "out"
    result = subprocess.run([sys.executable, "-c", _DEFAULT_PATH, str(shared_data / "video/pose2sim-demo"),
                             str(tmp_path / "data"), str(output)], env=environment, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    for name in ("detections.npz", "markers.trc", "markers-augmented.trc", "joint-centres.trc"):
        assert (output / name).stat().st_size > 0, name


@pytest.fixture
def without_torch(monkeypatch):
    """torch and torchvision absent for the code under test (``find_spec`` None, import fails)."""
    monkeypatch.setitem(sys.modules, "torch", None)
    monkeypatch.setitem(sys.modules, "torchvision", None)


@pytest.mark.realdata
def test_finding_8_the_anatomical_detector_without_torch_names_the_extra(shared_data, tmp_path, without_torch):
    """``detect --detector rcnn:…`` in an install without torch fails in one line naming the extra."""
    checkpoint = tmp_path / "lab.pt"
    checkpoint.write_bytes(b"PK" + b"\0" * 100)
    demo = shared_data / "video/pose2sim-demo"
    result = CliRunner().invoke(cli, ["detect", *map(str, sorted((demo / "videos").glob("cam0*.mp4"))),
                                      "--calibration", str(demo / "calibration/Calib_qualisys.toml"),
                                      "--detector", f"rcnn:{checkpoint}", "-o", str(tmp_path / "det.npz")])
    assert result.exit_code == 2, result.output
    assert "error [extra-not-installed]: the anatomical detector needs PyTorch" in result.output
    assert not (tmp_path / "det.npz").exists()
