"""The session report as a PDF to file (``GET /sessions/{id}/report.pdf``): A4 portrait, the subject, the
session's date and the lab in a header on every page, "page i of n" in the footer, text as text (searchable,
extractable) and the curves as vector paths.

Why matplotlib's PDF backend: it is already a dependency (the kinematics plots), well kept, and its PDF output
draws lines and bands as vector paths and text as real text; a report of tables and curves needs nothing a
layout library (reportlab, WeasyPrint) would add, and no second drawing stack has to agree with the plots. The
text uses the PDF's standard Helvetica (``pdf.use14corefonts``): every reader has it, it prints crisply and
the strings stay plain in the content streams, which is what text search and extraction read.

Input: the report document (``api.schemas.reports.SessionReportOut`` as JSON: dates as ISO strings). Units
as there: angles in degrees over 0–100 % of the gait cycle.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_pdf import FigureCanvasPdf, PdfPages
from matplotlib.figure import Figure

#: A4 portrait, inches.
A4_IN = (8.27, 11.69)
_SIDE_COLOURS = {"right": "#1b7837", "left": "#b2182b"}
_BAND_COLOUR = "#bbbbbb"
_RC = {"pdf.use14corefonts": True, "pdf.compression": 6, "axes.unicode_minus": False, "font.family": "sans-serif",
       "font.sans-serif": ["Helvetica"], "font.size": 8, "axes.titlesize": 9, "axes.labelsize": 8,
       "xtick.labelsize": 7, "ytick.labelsize": 7, "legend.fontsize": 7}
#: Layout in figure fractions: the header's and the footer's lines, the body between them.
_TOP, _BOTTOM, _LEFT = 0.93, 0.06, 0.07
_LINE = 0.0145
_CURVES_PER_PAGE = 8


def _fmt(value: float | None, decimals: int = 2) -> str:
    return "–" if value is None else f"{value:.{decimals}f}"


def _stat(stat: dict[str, Any] | None, decimals: int) -> str:
    return "–" if stat is None else f"{stat['mean']:.{decimals}f} ± {stat['sd']:.{decimals}f} (n {stat['n']})"


def _decimals(unit: str) -> int:
    return {"m": 3, "s": 3, "m/s": 3}.get(unit, 1)


class _Page:
    """One A4 page: a figure with the header and the footer, and a cursor (``y``, figure fraction) for text."""

    def __init__(self, report: dict[str, Any], title: str) -> None:
        self.figure = Figure(figsize=A4_IN)
        FigureCanvasPdf(self.figure)
        self.report = report
        self.y = _TOP - 0.035
        subject, session = report["subject"], report["session"]
        header = f"Subject {subject['code']}   ·   Session {session['date']}   ·   {report['lab']['name']}"
        self.figure.text(_LEFT, 0.965, header, fontsize=10, weight="bold")
        self.figure.text(1 - _LEFT, 0.965, "Gait report", fontsize=10, ha="right")
        self.figure.add_artist(matplotlib.lines.Line2D([_LEFT, 1 - _LEFT], [0.955, 0.955], lw=0.6, color="k"))
        self.figure.text(_LEFT, _TOP, title, fontsize=12, weight="bold")

    def footer(self, number: int, total: int, generated: str) -> None:
        self.figure.add_artist(matplotlib.lines.Line2D([_LEFT, 1 - _LEFT], [0.04, 0.04], lw=0.4, color="k"))
        self.figure.text(_LEFT, 0.025, f"anatomocap session report, generated {generated}", fontsize=7)
        self.figure.text(1 - _LEFT, 0.025, f"Page {number} of {total}", fontsize=7, ha="right")

    def heading(self, text: str) -> None:
        self.y -= 0.6 * _LINE
        self.figure.text(_LEFT, self.y, text, fontsize=10, weight="bold")
        self.y -= 1.3 * _LINE

    def paragraph(self, text: str, width: int = 120, size: float = 8) -> None:
        for line in textwrap.wrap(text, width) or [""]:
            self.figure.text(_LEFT, self.y, line, fontsize=size)
            self.y -= _LINE * size / 8

    def table(self, columns: Sequence[tuple[str, float]], rows: Sequence[Sequence[str]]) -> None:
        """``columns`` (heading, left edge as a fraction of the text width), ``rows`` of strings."""
        width = 1 - 2 * _LEFT
        for heading, x in columns:
            self.figure.text(_LEFT + x * width, self.y, heading, fontsize=7.5, weight="bold")
        self.y -= 0.35 * _LINE
        self.figure.add_artist(matplotlib.lines.Line2D([_LEFT, 1 - _LEFT], [self.y, self.y], lw=0.4,
                                                       color="#555555"))
        self.y -= _LINE
        for row in rows:
            for (_, x), cell in zip(columns, row, strict=True):
                self.figure.text(_LEFT + x * width, self.y, cell, fontsize=7.5)
            self.y -= _LINE

    def fits(self, lines: int) -> bool:
        return self.y - lines * _LINE > _BOTTOM


def _summary_page(report: dict[str, Any]) -> _Page:
    page = _Page(report, "Session summary")
    subject, session = report["subject"], report["session"]
    age = "–" if subject["age_years"] is None else f"{subject['age_years']} years"
    page.table([("Subject", 0), ("Sex", 0.16), ("Age", 0.28), ("Height", 0.42), ("Mass", 0.56),
                ("Birth year", 0.70)],
               [[subject["code"], subject["sex"] or "–", age, f"{_fmt(subject['height_m'])} m",
                 f"{_fmt(subject['mass_kg'], 1)} kg", str(subject["birth_year"] or "–")]])
    page.y -= 0.5 * _LINE
    page.table([("Date", 0), ("Condition", 0.16), ("Assistive device", 0.50)],
               [[str(session["date"]), session["condition"] or "–", session["assistive_device"] or "none"]])
    if session["notes"]:
        page.paragraph(f"Notes: {session['notes']}")
    page.heading("Trials")
    page.table([("Trial", 0), ("Name", 0.08), ("Kind", 0.30), ("In the report", 0.44), ("Cycles R / L", 0.62),
                ("Why not", 0.76)],
               [[str(t["id"]), t["name"] or "–", t["kind"], t["status"],
                 f"{t['cycles']['right']} / {t['cycles']['left']}", textwrap.shorten(t["reason"] or "", 30)]
                for t in report["trials"]])
    page.heading("Gait parameters (mean ± SD over cycles)")
    page.table([("Parameter", 0), ("Unit", 0.2), ("Right", 0.3), ("Left", 0.55), ("Symmetry index", 0.8)],
               [[p["label"], p["unit"], _stat(p["right"], _decimals(p["unit"])),
                 _stat(p["left"], _decimals(p["unit"])),
                 "–" if p["symmetry_index_percent"] is None else f"{p['symmetry_index_percent']:+.1f} %"]
                for p in report["parameters"]])
    page.paragraph("Symmetry index = 100 × (right − left) / mean of both sides; 0 is symmetric.", size=7)
    comparison = report["comparison"]
    if comparison is not None:
        other = comparison["other"]["session"]
        page.heading(f"Compared with the session of {other['date']}"
                     f"{' (' + other['condition'] + ')' if other['condition'] else ''}")
        page.table([("Parameter", 0), ("Side", 0.2), ("This", 0.3), ("Other", 0.43), ("Difference", 0.56),
                    ("MDC", 0.7), ("Exceeds MDC", 0.82)],
                   [[d["name"].replace("_", " "), d["side"], _fmt(d["this"], 3), _fmt(d["other"], 3),
                     _fmt(d["difference"], 3), _fmt(d["mdc"], 3),
                     {True: "yes", False: "no", None: "–"}[d["exceeds_mdc"]]] for d in comparison["differences"]])
        page.paragraph(comparison["mdc_note"], size=7)
    page.heading("Reference band")
    page.paragraph(report["reference_group"]["note"])
    return page


def _quality_page(report: dict[str, Any]) -> _Page:
    page = _Page(report, "Data quality")
    for q in report["quality"]:
        marker_set = q["marker_set"]
        calibration = q["calibration"]
        expected = q["expected_angle_error"]
        page.heading(f"Trial {q['trial_id']}{'  (SIMULATED data)' if q['simulated'] else ''}")
        page.table([("Markers", 0), ("IK marker set", 0.16), ("Reconstructed", 0.32), ("Outside calibration", 0.48),
                    ("IK residual mean / max", 0.68)],
                   [[marker_set["kind"] if marker_set else "not recorded", q["kinematics_marker_set"],
                     "–" if q["reconstructed_share"] is None else f"{100 * q['reconstructed_share']:.1f} %",
                     "–" if q["share_uncovered"] is None else f"{100 * q['share_uncovered']:.1f} %",
                     f"{_fmt(q['ik_residual_mean_mm'], 1)} / {_fmt(q['ik_residual_max_mm'], 1)} mm"]])
        page.table([("Calibration", 0), ("Method", 0.16), ("Status", 0.32), ("Reprojection RMS", 0.48),
                    ("Held-out wand error", 0.68)],
                   [[str(calibration["id"]), calibration["method"], calibration["status"],
                     f"{_fmt(calibration['reprojection_rms_px'])} px" if calibration["reprojection_rms_px"]
                     is not None else "not recorded",
                     f"{_fmt(calibration['held_out_error_mm'], 1)} mm" if calibration["held_out_error_mm"]
                     is not None else "not recorded"]])
        if marker_set:
            page.paragraph(marker_set["reason"], size=7)
        page.paragraph(f"Scaling: {q['scaling_description']}", size=7)
        page.paragraph("Expected error of the angles: " + (
            f"{expected['mean_rmse_deg']:.2f}° mean RMSE against marker-based IK ({expected['source']})"
            if expected else "not measured for this marker set and scaling"), size=7)
        if not page.fits(8):
            break
    page.heading("Notes")
    for note in report["notes"]:
        page.paragraph(note, size=7)
    return page


def _draw_curve(axes, curve: dict[str, Any] | None, colour: str, label: str, dashed: bool = False) -> None:
    if curve is None:
        return
    cycle = np.arange(len(curve["mean_deg"]))
    mean, sd = np.asarray(curve["mean_deg"]), np.asarray(curve["sd_deg"])
    axes.plot(cycle, mean, color=colour, lw=1.0, ls="--" if dashed else "-", label=label)
    if not dashed:
        axes.fill_between(cycle, mean - sd, mean + sd, color=colour, alpha=0.15, lw=0)


def _curve_page(report: dict[str, Any], curves: Sequence[dict[str, Any]]) -> _Page:
    comparison = report["comparison"]
    others = {c["coordinate"]: c for c in comparison["other"]["curves"]} if comparison else {}
    page = _Page(report, "Joint angles over the gait cycle (mean ± SD)")
    rows = (len(curves) + 1) // 2
    grid = page.figure.add_gridspec(rows, 2, left=0.1, right=0.95, top=_TOP - 0.04, bottom=0.11,
                                    hspace=0.55, wspace=0.28)
    for i, curve in enumerate(curves):
        axes = page.figure.add_subplot(grid[i // 2, i % 2])
        band = curve["reference_band"]
        if band is not None:
            cycle = np.arange(len(band["mean_deg"]))
            mean, sd = np.asarray(band["mean_deg"]), np.asarray(band["sd_deg"])
            axes.fill_between(cycle, mean - sd, mean + sd, color=_BAND_COLOUR, alpha=0.6, lw=0,
                              label="reference ± SD")
        for side, colour in _SIDE_COLOURS.items():
            _draw_curve(axes, curve[side], colour, side)
            if curve["coordinate"] in others:
                _draw_curve(axes, others[curve["coordinate"]][side], colour,
                            f"{side}, {comparison['other']['session']['date']}", dashed=True)
        axes.set_title(f"{curve['label']} ({curve['plane']})")
        axes.set_xlim(0, 100)
        axes.set_xlabel("gait cycle (%)")
        axes.set_ylabel("angle (°)")
        axes.grid(lw=0.3, color="#dddddd")
    handles, labels = page.figure.axes[0].get_legend_handles_labels()
    page.figure.legend(handles, labels, loc="lower center", ncol=min(5, len(labels)), frameon=False,
                       bbox_to_anchor=(0.5, 0.065))
    page.figure.text(_LEFT, 0.05, "Solid: this session, shaded ± SD; dashed: the compared session; grey: the lab's "
                                  "reference band. " + report["reference_group"]["note"], fontsize=6.5)
    return page


def report_pdf(report: dict[str, Any]) -> bytes:
    """The report document (``SessionReportOut`` as JSON) as PDF bytes: the summary, the curves (eight a page)
    and the data quality."""
    with matplotlib.rc_context(_RC):
        pages = [_summary_page(report)]
        curves = report["curves"]
        pages += [_curve_page(report, curves[i:i + _CURVES_PER_PAGE])
                  for i in range(0, len(curves), _CURVES_PER_PAGE)]
        pages.append(_quality_page(report))
        generated = str(report["generated_at"])[:16].replace("T", " ") + " UTC"
        buffer = io.BytesIO()
        with PdfPages(buffer, metadata={"Title": f"Gait report, subject {report['subject']['code']}, "
                                                 f"session {report['session']['date']}",
                                        "Subject": f"{report['lab']['name']}", "Creator": "anatomocap"}) as pdf:
            for number, page in enumerate(pages, start=1):
                page.footer(number, len(pages), generated)
                pdf.savefig(page.figure)
        return buffer.getvalue()
