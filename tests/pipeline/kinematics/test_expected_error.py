"""The expected error of the angles is quoted for the triangulation method the markers were made with."""

from __future__ import annotations

import json

from anatomocap.benchmarks.kinematics_error import RECORDINGS, expected_error_document
from anatomocap.pipeline.kinematics.marker_sets import resource
from anatomocap.pipeline.kinematics.run import EXPECTED_ERROR, expected_error


def test_each_method_quotes_its_own_figures_labelled():
    """A trial triangulated with ``strategic`` quoted the temporal figures (the file held only the default's)."""
    strategic, temporal = expected_error("rris40", "strategic"), expected_error("rris40", "temporal")
    assert strategic["measured"] and temporal["measured"]
    assert strategic["method"] == "strategic" and "strategic triangulation" in strategic["source"]
    assert temporal["method"] == "temporal" and "temporal triangulation" in temporal["source"]
    # docs/benchmarks.md: the anatomical path's RRIS mean RMSE is 1.86° strategic against 0.80° temporal
    assert strategic["mean_rmse_deg"] > temporal["mean_rmse_deg"] + 0.5, (strategic, temporal)
    assert strategic["per_coordinate"]["knee_angle_l"]["rmse_deg"] == 3.49        # the recorded file's figure
    assert "strategic method" in strategic["note"]


def test_markers_that_do_not_say_get_the_default_and_an_unmeasured_method_gets_none():
    unknown = expected_error("lstm", None)
    assert unknown["method"] == "temporal"
    assert unknown == {**expected_error("lstm", "temporal"), "note": unknown["note"]}
    assert "do not record how they were triangulated" in unknown["note"]
    weighted = expected_error("lstm", "weighted")
    assert not weighted["measured"] and weighted["mean_rmse_deg"] is None and "weighted" in weighted["note"]
    assert not expected_error("body25b", "temporal")["measured"]


def test_the_benchmark_writes_the_format_the_summary_reads():
    """The recorded file is what ``expected_error_document`` makes of its rows: per method, marker set and
    coordinate the recording with the larger RMSE."""
    recorded = json.loads(resource(*EXPECTED_ERROR).read_text(encoding="utf-8"))
    paths = {"lstm": "augmented", "rris40": "anatomical"}
    rows: dict = {}
    for method, figures in recorded["methods"].items():
        for marker_set, measured in figures["marker_sets"].items():
            for name, entry in measured["per_coordinate"].items():
                for label, *_ in RECORDINGS:
                    scale = 1.0 if label == entry["recording"] else 0.5
                    cell = {"rmse_deg": entry["rmse_deg"] * scale, "bias_deg": entry["bias_deg"]}
                    rows.setdefault(method, {}).setdefault(label, {}).setdefault(
                        paths[marker_set], {"coordinates": {}})["coordinates"][name] = cell
    document = expected_error_document(rows, 0)
    assert document["default_method"] == recorded["default_method"] == "temporal"
    for method in recorded["methods"]:
        assert document["methods"][method]["marker_sets"] == recorded["methods"][method]["marker_sets"], method
