"""The session report through the REST API (#33): a subject with two sessions, each a static and a walking
trial (the second visit two walks) processed with kinematics on the SIMULATED scene; the JSON report equals
the trials' own gait.json; the PDF compared with the earlier visit is an A4 document with its text as text;
another lab's users get 404 for both; leaving a trial out changes the report; the reference band without and
with a group; a session without kinematics says what to process first.

One test, on PostgreSQL only (the lab deployment's database): its four kinematics runs are most of its time,
and the report's queries are the services' own, tested on both databases elsewhere."""

from __future__ import annotations

import re

import numpy as np
import pytest

from anatomocap.api.schemas.reports import SessionReportOut
from anatomocap.db.enums import JobStatus
from anatomocap.services.runner import run_inline
from tests.api.conftest import assert_problem
from tests.api.test_documents import assert_describes
from tests.api.trial_files import make_trial, upload_inputs
from tests.io.pdf_text import page_texts

SIDES = ("right", "left")


def _ok(response, status=200):
    assert response.status_code == status, response.text
    return response.json()


def _processed(world, app, scene, session_id: int, rig_id: int, kind: str, name: str, stages: list[str]) -> dict:
    trial = _ok(world.call("clinician_a", "POST", "/trials", json={
        "session_id": session_id, "rig_id": rig_id, "kind": kind, "name": name}), 201)
    upload_inputs(world, "clinician_a", trial["id"], scene, ground_truth=False)
    job = _ok(world.call("clinician_a", "POST", f"/trials/{trial['id']}/process", json={"stages": stages}), 202)
    finished = run_inline(app.state.database, app.state.storage, job["id"])
    assert finished.status is JobStatus.succeeded, finished.problem
    return trial


def _gait(world, trial_id: int) -> dict:
    return _ok(world.call("clinician_a", "GET", f"/trials/{trial_id}/kinematics/gait.json"))


@pytest.mark.parametrize("backend", ["postgresql"])
def test_session_report_json_pdf_comparison_band_and_access(world, app, scene):
    first_walk = make_trial(world, scene, user="clinician_a")
    first_id, rig_id = first_walk["session_id"], first_walk["rig_id"]
    subject_id = _ok(world.call("clinician_a", "GET", f"/sessions/{first_id}"))["subject_id"]
    _ok(world.call("clinician_a", "PATCH", f"/subjects/{subject_id}",
                   json={"height_m": 1.7, "mass_kg": 65.0, "birth_year": 1980}))

    # Not processed yet: the report says which trial to process with which stage.
    problem = assert_problem(world.call("clinician_a", "GET", f"/sessions/{first_id}/report"), 409,
                             "report-not-ready")
    assert f"trial {first_walk['id']}" in problem["detail"] and "kinematics" in problem["detail"]
    assert problem["to_process"] == [first_walk["id"]]

    _processed(world, app, scene, first_id, rig_id, "static", "static", ["triangulate"])
    upload_inputs(world, "clinician_a", first_walk["id"], scene, ground_truth=False)
    job = _ok(world.call("clinician_a", "POST", f"/trials/{first_walk['id']}/process",
                         json={"stages": ["report", "kinematics"]}), 202)
    assert run_inline(app.state.database, app.state.storage, job["id"]).status is JobStatus.succeeded

    second = _ok(world.call("clinician_a", "POST", "/sessions", json={
        "subject_id": subject_id, "date": "2024-09-10", "condition": "6 months after surgery",
        "assistive_device": "cane", "notes": "walked without pain"}), 201)
    second_static = _processed(world, app, scene, second["id"], rig_id, "static", "static", ["triangulate"])
    walks = [_processed(world, app, scene, second["id"], rig_id, "dynamic", f"walk {i}", ["kinematics"])
             for i in (1, 2)]

    # The first visit's report: its numbers are the walk's own gait.json.
    report = _ok(world.call("clinician_a", "GET", f"/sessions/{first_id}/report"))
    assert_describes(SessionReportOut, report)
    gait = _gait(world, first_walk["id"])
    assert report["subject"]["code"] == "S01" and report["subject"]["age_years"] == 2024 - 1980
    assert report["lab"]["name"] == "lab A" and report["session"]["date"] == "2024-03-04"
    assert [(t["kind"], t["status"]) for t in report["trials"]] == [("validation", "used"), ("static", "static")]
    for row in report["parameters"]:
        for side in SIDES:
            assert row[side] == gait["spatiotemporal"][side][row["name"]], (row["name"], side)
    speed = next(r for r in report["parameters"] if r["name"] == "speed_m_s")
    right, left = speed["right"]["mean"], speed["left"]["mean"]
    assert speed["symmetry_index_percent"] == round(100 * (right - left) / ((right + left) / 2), 2)
    assert {c["coordinate"] for c in report["curves"]} >= {"pelvis_tilt", "hip_flexion", "knee_angle",
                                                           "ankle_angle"}
    for curve in report["curves"]:
        for side in SIDES:
            if curve["coordinate"] != "pelvis_rotation":
                assert curve[side] == gait["curves"][curve["coordinate"]][side]
    # Pelvis rotation relative to the walk (issue 30's −97…−87°): the trial's curves less one constant angle,
    # their circular mean zero; the SDs the trial's own. The kinematics already turns the walk to face the
    # model's +X (#29, summary["heading"]), so the constant left is small.
    rotation = next(c for c in report["curves"] if c["coordinate"] == "pelvis_rotation")
    for side in SIDES:
        own = gait["curves"]["pelvis_rotation"][side]
        shift = (np.array(own["mean_deg"]) - np.array(rotation[side]["mean_deg"]) + 180) % 360 - 180
        assert np.ptp(shift) < 1e-3 and abs(shift[0]) < 15 and rotation[side]["sd_deg"] == own["sd_deg"]
    both = np.deg2rad([v for side in SIDES for v in rotation[side]["mean_deg"]])
    assert abs(np.rad2deg(np.arctan2(np.sin(both).mean(), np.cos(both).mean()))) < 1e-2
    for curve in report["curves"]:
        assert curve["reference_band"] is None and curve["reference_band_by_side"] == {}
        assert len(curve["right"]["mean_deg"]) == 101
    assert report["reference_group"]["exists"] is False and "no reference group" in report["reference_group"]["note"]
    (quality,) = report["quality"]
    assert quality["trial_id"] == first_walk["id"] and quality["scaling"] == "static-trial"
    assert quality["marker_set"]["kind"] == "anatomical" and quality["kinematics_marker_set"] == "rris40"
    assert 0 < quality["reconstructed_share"] <= 1 and quality["ik_residual_mean_mm"] > 0
    assert quality["expected_angle_error"] == {"mean_rmse_deg": gait["expected_error"]["mean_rmse_deg"],
                                               "source": gait["expected_error"]["source"]}
    assert quality["simulated"] is True
    assert report["comparison"] is None

    # The second visit, two walks pooled, compared with the first.
    compared = _ok(world.call("clinician_a", "GET", f"/sessions/{second['id']}/report",
                              params={"compare_to": first_id}))
    assert compared["session"]["assistive_device"] == "cane"
    assert [t["status"] for t in compared["trials"]] == ["static", "used", "used"]
    assert compared["trials"][0]["id"] == second_static["id"]
    gaits = [_gait(world, w["id"]) for w in walks]
    cadence = next(r for r in compared["parameters"] if r["name"] == "cadence_steps_per_min")
    values = [g["spatiotemporal"]["right"]["cadence_steps_per_min"] for g in gaits]
    n = sum(v["n"] for v in values)
    mean = sum(v["n"] * v["mean"] for v in values) / n
    assert cadence["right"]["n"] == n and cadence["right"]["mean"] == pytest.approx(mean, abs=1e-6)
    comparison = compared["comparison"]
    assert comparison["other"]["session"]["id"] == first_id
    assert comparison["other"]["parameters"] == report["parameters"]
    assert [c["right"] for c in comparison["other"]["curves"]] == [c["right"] for c in report["curves"]]
    differences = {(d["name"], d["side"]): d for d in comparison["differences"]}
    first_cadence = gait["spatiotemporal"]["right"]["cadence_steps_per_min"]["mean"]
    assert differences["cadence_steps_per_min", "right"]["difference"] == pytest.approx(
        cadence["right"]["mean"] - first_cadence, abs=1e-6)
    # The second visit has two walks: the lab's repeated trials give every MDC (here the same recording twice:
    # an SEM of 0, so no difference exceeds it only if there is none).
    assert comparison["mdc_source"] == "lab-repeated-trials" and "SEM" in comparison["mdc_note"]
    for d in comparison["differences"]:
        assert d["mdc_source"] == "lab-repeated-trials" and d["exceeds_mdc"] is (abs(d["difference"]) > d["mdc"])

    pdf = world.call("clinician_a", "GET", f"/sessions/{second['id']}/report.pdf", params={"compare_to": first_id})
    assert pdf.status_code == 200 and pdf.headers["content-type"] == "application/pdf"
    assert pdf.content.startswith(b"%PDF-") and b"attachment" in pdf.headers["content-disposition"].encode()
    pages = len(re.findall(rb"/Type\s*/Page\b", pdf.content))
    assert pages >= 3 and re.search(rb"/MediaBox\s*\[\s*0 0 595\.44 841\.68\s*\]", pdf.content)
    text = "\n".join(page_texts(pdf.content))
    assert text.count("Subject S01") == pages and text.count("lab A") >= pages
    assert text.count("Session 2024-09-10") == pages
    assert all(f"Page {i} of {pages}" in text for i in range(1, pages + 1))
    assert "Compared with the session of 2024-03-04" in text and "Cadence" in text and "cane" in text

    # Another lab sees neither document, nor can it compare with this lab's session.
    for path in (f"/sessions/{second['id']}/report", f"/sessions/{second['id']}/report.pdf"):
        assert_problem(world.call("clinician_b", "GET", path), 404, "not-found")
        assert_problem(world.call("clinician_b", "GET", path, params={"compare_to": first_id}), 404, "not-found")
    assert_problem(world.call("clinician_b", "PUT", f"/sessions/{second['id']}/report/left-out",
                              json={"trial_ids": []}), 404, "not-found")

    # Another subject's session cannot be compared; a session without a processed walk says what to process.
    other_subject = _ok(world.call("clinician_a", "POST", "/subjects", json={"code": "S02"}), 201)
    other_session = _ok(world.call("clinician_a", "POST", "/sessions", json={
        "subject_id": other_subject["id"], "date": "2024-05-01"}), 201)
    problem = assert_problem(world.call("clinician_a", "GET", f"/sessions/{first_id}/report",
                                        params={"compare_to": other_session["id"]}), 422, "invalid-compare")
    assert "S02" in problem["detail"]
    assert_problem(world.call("clinician_a", "GET", f"/sessions/{first_id}/report",
                              params={"compare_to": first_id}), 422, "invalid-compare")
    problem = assert_problem(world.call("clinician_a", "GET", f"/sessions/{other_session['id']}/report.pdf"), 409,
                             "report-not-ready")
    assert "no walking trial" in problem["detail"]

    # Leaving a walk out changes the report; a trial of another session is refused, nothing changes.
    assert_problem(world.call("clinician_a", "PUT", f"/sessions/{second['id']}/report/left-out",
                              json={"trial_ids": [first_walk["id"]]}), 422, "invalid-input")
    left = _ok(world.call("clinician_a", "PUT", f"/sessions/{second['id']}/report/left-out",
                          json={"trial_ids": [walks[1]["id"]]}))
    assert left == {"session_id": second["id"], "trial_ids": [walks[1]["id"]]}
    one_walk = _ok(world.call("clinician_a", "GET", f"/sessions/{second['id']}/report"))
    assert [t["status"] for t in one_walk["trials"]] == ["static", "used", "left-out"]
    assert one_walk["trials"][2]["left_out"] is True
    for row in one_walk["parameters"]:
        for side in SIDES:
            assert row[side] == gaits[0]["spatiotemporal"][side][row["name"]]
    assert [q["trial_id"] for q in one_walk["quality"]] == [walks[0]["id"]]
    compared_again = _ok(world.call("clinician_a", "GET", f"/sessions/{second['id']}/report",
                                    params={"compare_to": first_id}))
    assert compared_again["comparison"]["mdc_source"] == "mixed"      # no repeated walks left: the benchmark's
    sources = {d["name"]: d["mdc_source"] for d in compared_again["comparison"]["differences"]}
    assert sources["stance_share_percent"] == "benchmark" and sources["stride_length_m"] == "unavailable"

    # The reference group: lab managers only; the band is the group's cycles, both sides pooled.
    assert_problem(world.call("clinician_a", "PUT", f"/sessions/{first_id}/reference",
                              json={"in_reference_group": True}), 403, "forbidden")
    assert_problem(world.call("manager_b", "PUT", f"/sessions/{first_id}/reference",
                              json={"in_reference_group": True}), 404, "not-found")
    marked = _ok(world.call("manager_a", "PUT", f"/sessions/{first_id}/reference", json={"in_reference_group": True}))
    assert marked["in_reference_group"] is True
    listed = _ok(world.call("clinician_a", "GET", "/sessions", params={"in_reference_group": True}))
    assert [s["id"] for s in listed["items"]] == [first_id]
    banded = _ok(world.call("clinician_a", "GET", f"/sessions/{second['id']}/report"))
    group = banded["reference_group"]
    cycles = sum(gait["spatiotemporal"][side]["cycles"] for side in SIDES)
    assert group == {"exists": True, "sessions": 1, "subjects": 1, "cycles": cycles,
                     "includes_this_session": False, "note": group["note"]}
    assert f"{cycles} cycles" in group["note"]
    knee = next(c for c in banded["curves"] if c["coordinate"] == "knee_angle")
    r, lt = gait["curves"]["knee_angle"]["right"], gait["curves"]["knee_angle"]["left"]
    n_r, n_l = r["cycles"], lt["cycles"]
    mean = (n_r * np.array(r["mean_deg"]) + n_l * np.array(lt["mean_deg"])) / (n_r + n_l)
    variance = (n_r * (np.array(r["sd_deg"]) ** 2 + (np.array(r["mean_deg"]) - mean) ** 2)
                + n_l * (np.array(lt["sd_deg"]) ** 2 + (np.array(lt["mean_deg"]) - mean) ** 2)) / (n_r + n_l)
    band = knee["reference_band"]
    assert band["cycles"] == n_r + n_l and band["sessions"] == 1
    np.testing.assert_allclose(band["mean_deg"], mean, atol=1e-4)
    np.testing.assert_allclose(band["sd_deg"], np.sqrt(variance), atol=1e-4)
    assert knee["reference_band_by_side"]["right"] == {**r, "sessions": 1}
    pelvis = next(c for c in banded["curves"] if c["coordinate"] == "pelvis_list")
    assert pelvis["reference_band"] is None       # one signal cut at each side's heel strikes: never pooled
    assert pelvis["reference_band_by_side"]["left"] == {**gait["curves"]["pelvis_list"]["left"], "sessions": 1}
    banded_first = _ok(world.call("clinician_a", "GET", f"/sessions/{first_id}/report"))
    assert banded_first["reference_group"]["includes_this_session"] is True
    assert banded_first["session"]["in_reference_group"] is True
