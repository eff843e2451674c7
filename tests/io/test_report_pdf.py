"""The session report's PDF from a document made here (a long session: 24 walks, so that its tables run onto
further pages): A4 pages, each with the header and "page i of n", the text extractable as text, every trial's
row present, nothing drawn into the footer."""

from __future__ import annotations

import re

import numpy as np

from anatomocap.core import gait_pooling
from anatomocap.core.gait import CYCLE_SAMPLES, SIDES
from anatomocap.io.report_pdf import A4_IN, report_page_images, report_pdf
from tests.io.pdf_text import page_texts

N_WALKS = 24


def _gait(rng: np.random.Generator) -> dict:
    phase = np.linspace(0, 2 * np.pi, CYCLE_SAMPLES)
    curves = {name: {side: {"mean_deg": list(np.round(20 * np.sin(phase + rng.normal()), 4)),
                            "sd_deg": list(np.round(np.abs(rng.normal(2, 0.5, CYCLE_SAMPLES)), 4)), "cycles": 3}
                     for side in SIDES} for name in gait_pooling.CURVES}
    stats = {name: {"mean": float(rng.uniform(0.5, 100)), "sd": 0.1, "n": 3} for name in gait_pooling.PARAMETERS}
    return {"walking": True, "spatiotemporal": {side: {"cycles": 3, **stats} for side in SIDES}, "curves": curves}


def _report() -> dict:
    rng = np.random.default_rng(1)
    gaits = [_gait(rng) for _ in range(N_WALKS)]
    others = gaits[:2]
    parameters = gait_pooling.parameter_rows(gaits)
    other_parameters = gait_pooling.parameter_rows(others)
    differences, _ = gait_pooling.parameter_differences(parameters, other_parameters, [gaits], {"speed_m_s": 0.01})
    session = {"id": 2, "date": "2025-01-31", "condition": "after surgery", "assistive_device": "cane",
               "notes": "tired at the end", "in_reference_group": False}
    calibration = {"id": 4, "method": "mocap", "status": "active", "reprojection_rms_px": 0.41,
                   "held_out_error_mm": 1.2}
    return {
        "format": "anatomocap-session-report", "version": 1, "generated_at": "2025-02-01T10:00:00Z",
        "lab": {"id": 1, "name": "Gait lab Nord"},
        "subject": {"id": 1, "code": "P-0042", "sex": "female", "birth_year": 1961, "age_years": 64,
                    "height_m": 1.62, "mass_kg": 58.0},
        "session": session,
        "trials": [{"id": 100 + i, "name": f"walk {i}", "kind": "dynamic", "status": "used", "left_out": False,
                    "reason": None, "job_id": i, "cycles": {"right": 3, "left": 3}} for i in range(N_WALKS)],
        "parameters": parameters,
        "curves": gait_pooling.curve_sets(gaits, gait_pooling.reference_bands([gaits[:3], gaits[3:5]])),
        "reference_group": {"exists": True, "sessions": 2, "subjects": 2, "cycles": 30,
                            "includes_this_session": False, "note": "Reference band: 30 cycles."},
        "quality": [{"trial_id": 100 + i, "marker_set": None, "kinematics_marker_set": "lstm",
                     "reconstructed_share": 0.98, "share_uncovered": 0.01, "ik_residual_mean_mm": 20.0,
                     "ik_residual_max_mm": 60.0, "scaling": "static-trial", "scaling_description": "from trial 99",
                     "calibration": calibration, "expected_angle_error": None, "simulated": False}
                    for i in range(N_WALKS)],
        "comparison": {"other": {"session": {**session, "id": 1, "date": "2024-06-01"}, "trials": [],
                                 "parameters": other_parameters, "curves": gait_pooling.curve_sets(others)},
                       "differences": differences, "mdc_source": "mixed", "mdc_note": "MDC95 from the lab."},
        "notes": ["Step width is not measured."],
    }


def test_a_long_session_runs_onto_further_pages_each_with_header_and_page_number():
    report = _report()
    pdf = report_pdf(report)
    pages = len(re.findall(rb"/Type\s*/Page\b", pdf))
    width, height = (round(72 * v, 2) for v in A4_IN)
    assert len(re.findall(rb"/MediaBox\s*\[\s*0 0 " + f"{width} {height}".encode(), pdf)) == pages
    texts = page_texts(pdf)
    assert len(texts) == pages >= 4         # summary (continued), curves, quality
    for number, text in enumerate(texts, start=1):
        assert "Subject P-0042" in text and "Session 2025-01-31" in text and "Gait lab Nord" in text
        assert f"Page {number} of {pages}" in text
    everything = "\n".join(texts)
    assert "Session summary (continued)" in everything
    for i in range(N_WALKS):
        assert f"walk {i}" in everything                     # every trial's row, none dropped
        assert everything.count(f"{100 + i}\n") >= 2         # in the trials table and the quality table
    assert "Compared with the session of 2024-06-01" in everything and "cane" in everything
    assert re.search(rb"/Font\b", pdf) and b"/Helvetica" in pdf and b"/Subtype /Image" not in pdf   # vector


def test_the_page_images_are_the_same_pages():
    images = report_page_images(_report(), dpi=30)
    assert len(images) == len(page_texts(report_pdf(_report())))
    assert all(image.startswith(b"\x89PNG") for image in images)
