"""``anatomocap augment`` on files: formats in and out, labels, and bad input that fails cleanly."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from anatomocap.cli.main import app
from anatomocap.core.synthetic.procedural import procedural_walk
from anatomocap.core.synthetic.wild_keypoints import wild_keypoints
from anatomocap.io.markers import read_markers, write_markers
from anatomocap.io.trc import read_trc, write_trc

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def keypoints():
    return wild_keypoints(procedural_walk(180, 60.0, rng=4))


@pytest.mark.parametrize(("source", "target"), [(".trc", ".trc"), (".c3d", ".csv"), (".csv", ".c3d")])
def test_augment_writes_labelled_markers_in_every_format(keypoints, tmp_path, source, target):
    inp, out, centres = tmp_path / f"kp{source}", tmp_path / f"markers{target}", tmp_path / "jc.trc"
    write_markers(keypoints, inp)
    result = invoke("augment", inp, "-o", out, "--height-m", "1.72", "--mass-kg", "70", "--joint-centres", centres)
    assert result.exit_code == 0, result.output
    assert "43 augmented markers (opencap-lstm-v0.3" in result.output
    assert "RHJC: Bell & Brand vs the augmenter's own hip centre" in result.output
    markers = read_markers(out)
    sources = markers.metadata["marker_sources"]
    assert sources["augmenter"]["name"] == "opencap-lstm-v0.3"
    assert sources["sources"]["LASIS"] == "augmented" and sources["sources"]["right_hip"] == "detected"
    assert markers.metadata["simulated"] is True  # made from the procedural subject
    asis_width = np.linalg.norm(markers.marker("RASIS") - markers.marker("LASIS"), axis=1)
    assert 0.15 < np.median(asis_width) < 0.35
    jc = read_trc(centres)
    assert np.isfinite(jc.marker("RHJC")).all() and np.isfinite(jc.marker("LKJC")).all()


def test_y_up_input_gives_the_same_markers(keypoints, tmp_path):
    write_trc(keypoints, tmp_path / "z.trc")
    write_trc(keypoints, tmp_path / "y.trc", y_up=True)
    for name in ("z", "y"):
        extra = ["--y-up"] if name == "y" else []
        assert invoke("augment", tmp_path / f"{name}.trc", "-o", tmp_path / f"{name}-out.trc", "--height-m", "1.7",
                      "--mass-kg", "70", *extra).exit_code == 0
    z, y = read_trc(tmp_path / "z-out.trc"), read_trc(tmp_path / "y-out.trc", y_up=True)
    np.testing.assert_allclose(y.marker("RPSIS"), z.marker("RPSIS"), atol=2e-4)


def test_bad_input_fails_with_one_line_and_leaves_the_output_alone(keypoints, tmp_path):
    out = tmp_path / "markers.trc"
    out.write_text("kept")
    cases = {
        "missing": (keypoints.select([n for n in keypoints.names if n != "left_heel"]), "1.7", "70",
                    "error [unknown-markers]: the augmenter needs keypoints the input lacks: left_heel"),
        "units": (keypoints.with_points(keypoints.points * 1000), "1.7", "70", "error [invalid-trajectories]: the "
                  "keypoints do not look like metres"),
        "gaps": (keypoints.with_points(np.full_like(keypoints.points, np.nan)), "1.7", "70",
                 "error [invalid-trajectories]: no frame has all the keypoints"),
        "height": (keypoints, "172", "70", "error [invalid-subject]: The anatomical markers need a height between "
                   "0.8 and 2.5 m; the subject's is 172 m (heights are in metres, not centimetres)"),
    }
    for name, (trajectories, height, mass, message) in cases.items():
        inp = tmp_path / f"{name}.trc"
        write_trc(trajectories, inp)
        result = runner.invoke(app, ["augment", str(inp), "-o", str(out), "--height-m", height, "--mass-kg", mass])
        assert result.exit_code == 2, (name, result.output)
        assert message in result.output, (name, result.output)
        assert out.read_text() == "kept"
    missing_mass = runner.invoke(app, ["augment", str(tmp_path / "height.trc"), "-o", str(out), "--height-m", "1.7"])
    assert missing_mass.exit_code == 2 and "--mass-kg" in missing_mass.output
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("markers")) == ["markers.trc"]
