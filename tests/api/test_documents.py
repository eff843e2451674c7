"""The models that describe the result documents in the OpenAPI document (``api/schemas/documents.py``) say
what the writers write: a document validates against its model and dumps back to the same JSON, so no member
is left out (a member the model lacks is dropped from the dump) and none is typed wrongly. Here on a report
the core writes with a camera-subset study (which the service's reports lack), calibration coverage and a
marker set; the routes' tests check the service's own report (with joint-centre errors and coverage), summary
and gait report the same way."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from pydantic import BaseModel, ValidationError

from anatomocap.api.schemas.documents import GaitDocument, TrialReportDocument
from anatomocap.core.calibration.coverage import coverage_summary
from anatomocap.core.evaluation.report import trial_report
from anatomocap.core.evaluation.subsets import camera_subset_study
from anatomocap.core.trajectories import Trajectories
from anatomocap.io.report_files import report_json_text


def assert_describes(model: type[BaseModel], document: dict) -> None:
    """``document`` (parsed JSON) is what ``model`` describes: it validates, and dumps back unchanged."""
    assert model.model_validate(document).model_dump(mode="json", exclude_unset=True) == document


def _report_with_its_optional_parts() -> dict:
    rng = np.random.default_rng(5)
    names = ("A", "B", "C")
    truth = Trajectories(rng.normal(scale=0.3, size=(8, 3, 3)), names, 50.0)
    points = truth.points + 0.004
    points[2, 1] = np.nan
    estimate = Trajectories(points, names, 50.0, metadata={"simulated": True})
    study = camera_subset_study(lambda combo: truth.points + 0.001 * len(combo), truth, ("c1", "c2", "c3"), names)
    ray_count = np.where(np.isfinite(points).all(axis=-1), 3.0, 0.0)
    report = trial_report(estimate, truth, method={"name": "strategic"}, config={"method": "strategic"},
                          ray_count=ray_count, max_ray_distance_m=np.full(ray_count.shape, 0.002),
                          subset_study=study)
    uncovered = np.zeros(ray_count.shape, dtype=bool)
    uncovered[4:6, 0] = True
    coverage = {**coverage_summary(uncovered, points, names), "uncovered_frames": {"A": [[4, 5]]}}
    marker_set = {"kind": "anatomical", "detector": "uploaded", "augmenter": None, "reason": "uploaded",
                  "sources": {name: "detected" for name in names}}
    return json.loads(report_json_text(replace(report, calibration_coverage=coverage, marker_set=marker_set)))


def test_the_report_model_describes_a_report_with_its_optional_parts():
    document = _report_with_its_optional_parts()
    assert document["subset_study"]["per_size"] and document["markers"]["per_marker"]["B"]["count"] == 7
    assert_describes(TrialReportDocument, document)


def test_a_member_the_model_lacks_or_mistypes_is_caught():
    document = _report_with_its_optional_parts()
    with pytest.raises(AssertionError):
        assert_describes(TrialReportDocument, {**document, "new_member": 1})
    with pytest.raises(ValidationError):
        assert_describes(TrialReportDocument, {**document, "n_frames": "eight"})
    # The gait report of a trial that is not a walk (pipeline.kinematics.run.gait_report's early answer).
    not_a_walk = {"walking": False, "events": None, "spatiotemporal": None, "curves": {}, "note": "not a walk"}
    assert_describes(GaitDocument, not_a_walk)
    with pytest.raises(ValidationError):
        assert_describes(GaitDocument, {**not_a_walk, "curves": {"knee_angle": {"right": {"mean_deg": [1.0]}}}})
