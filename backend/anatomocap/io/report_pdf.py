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
       "font.sans-serif": ["Helvetica", "DejaVu Sans"], "font.weight": "medium", "axes.titleweight": "medium",
       "font.size": 8, "axes.titlesize": 9, "axes.labelsize": 8, "xtick.labelsize": 7, "ytick.labelsize": 7,
       "legend.fontsize": 7}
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
    """One A4 page: a figure with the header, its title and (at the end) the footer; ``y`` is the text cursor
    (figure fraction)."""

    def __init__(self, report: dict[str, Any], title: str) -> None:
        self.figure = Figure(figsize=A4_IN)
        FigureCanvasPdf(self.figure)
        self.title = title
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

    def line(self, text: str, size: float = 8, x: float = _LEFT, **style) -> None:
        self.figure.text(x, self.y, text, fontsize=size, **style)

    def rule(self) -> None:
        self.figure.add_artist(matplotlib.lines.Line2D([_LEFT, 1 - _LEFT], [self.y, self.y], lw=0.4,
                                                       color="#555555"))


class _Flow:
    """Text pages that continue onto a new page ("… (continued)") wherever the next line would reach the
    footer; a table repeats its heading there."""

    def __init__(self, report: dict[str, Any], pages: list[_Page]) -> None:
        self.report, self.pages = report, pages

    def start(self, title: str) -> None:
        self.pages.append(_Page(self.report, title))

    @property
    def page(self) -> _Page:
        return self.pages[-1]

    def _room(self, lines: float) -> None:
        if self.page.y - lines * _LINE < _BOTTOM:
            self.start(self.page.title.removesuffix(" (continued)") + " (continued)")

    def heading(self, text: str) -> None:
        self._room(3.5)
        self.page.y -= 0.6 * _LINE
        self.page.line(text, 10, weight="bold")
        self.page.y -= 1.3 * _LINE

    def paragraph(self, text: str, width: int = 120, size: float = 8) -> None:
        for line in textwrap.wrap(text, width) or [""]:
            self._room(1)
            self.page.line(line, size)
            self.page.y -= _LINE * size / 8

    def space(self) -> None:
        self.page.y -= 0.5 * _LINE

    def _table_heading(self, columns: Sequence[tuple[str, float]]) -> None:
        for heading, x in columns:
            self.page.line(heading, 7.5, _LEFT + x * (1 - 2 * _LEFT), weight="bold")
        self.page.y -= 0.35 * _LINE
        self.page.rule()
        self.page.y -= _LINE

    def table(self, columns: Sequence[tuple[str, float]], rows: Sequence[Sequence[str]]) -> None:
        """``columns`` (heading, left edge as a fraction of the text width), ``rows`` of strings."""
        self._room(3)
        self._table_heading(columns)
        for row in rows:
            if self.page.y - _LINE < _BOTTOM:
                self._room(3)
                self._table_heading(columns)
            for (_, x), cell in zip(columns, row, strict=True):
                self.page.line(cell, 7.5, _LEFT + x * (1 - 2 * _LEFT))
            self.page.y -= _LINE


def _summary(flow: _Flow, report: dict[str, Any]) -> None:
    flow.start("Session summary")
    subject, session = report["subject"], report["session"]
    age = "–" if subject["age_years"] is None else f"{subject['age_years']} years"
    flow.table([("Subject", 0), ("Sex", 0.16), ("Age", 0.28), ("Height", 0.42), ("Mass", 0.56),
                ("Birth year", 0.70)],
               [[subject["code"], subject["sex"] or "–", age, f"{_fmt(subject['height_m'])} m",
                 f"{_fmt(subject['mass_kg'], 1)} kg", str(subject["birth_year"] or "–")]])
    flow.space()
    flow.table([("Date", 0), ("Condition", 0.16), ("Assistive device", 0.50)],
               [[str(session["date"]), session["condition"] or "–", session["assistive_device"] or "none"]])
    if session["notes"]:
        flow.paragraph(f"Notes: {session['notes']}")
    flow.heading("Trials")
    flow.table([("Trial", 0), ("Name", 0.08), ("Kind", 0.30), ("In the report", 0.44), ("Cycles R / L", 0.62),
                ("Why not", 0.76)],
               [[str(t["id"]), textwrap.shorten(t["name"] or "–", 30), t["kind"], t["status"],
                 f"{t['cycles']['right']} / {t['cycles']['left']}", textwrap.shorten(t["reason"] or "", 30)]
                for t in report["trials"]])
    flow.heading("Gait parameters (mean ± SD over cycles)")
    flow.table([("Parameter", 0), ("Unit", 0.2), ("Right", 0.3), ("Left", 0.55), ("Symmetry index", 0.8)],
               [[p["label"], p["unit"], _stat(p["right"], _decimals(p["unit"])),
                 _stat(p["left"], _decimals(p["unit"])),
                 "–" if p["symmetry_index_percent"] is None else f"{p['symmetry_index_percent']:+.1f} %"]
                for p in report["parameters"]])
    flow.paragraph("Symmetry index = 100 × (right − left) / mean of both sides; 0 is symmetric.", size=7)
    comparison = report["comparison"]
    if comparison is not None:
        other = comparison["other"]["session"]
        labels = {p["name"]: p["label"] for p in report["parameters"]}
        flow.heading(f"Compared with the session of {other['date']}"
                     f"{' (' + other['condition'] + ')' if other['condition'] else ''}")
        flow.table([("Parameter", 0), ("Side", 0.2), ("This", 0.3), ("Other", 0.43), ("Difference", 0.56),
                    ("MDC", 0.7), ("Exceeds MDC", 0.82)],
                   [[f"{labels[d['name']]} ({d['unit']})", d["side"], _fmt(d["this"], 3), _fmt(d["other"], 3),
                     _fmt(d["difference"], 3), _fmt(d["mdc"], 3),
                     {True: "yes", False: "no", None: "–"}[d["exceeds_mdc"]]] for d in comparison["differences"]])
        flow.paragraph(comparison["mdc_note"], size=7)
    flow.heading("Reference band")
    flow.paragraph(report["reference_group"]["note"])


def _percent(share: float | None) -> str:
    return "–" if share is None else f"{100 * share:.1f} %"


def _quality(flow: _Flow, report: dict[str, Any]) -> None:
    """One row per trial, one per calibration used, then each distinct sentence (marker set, scaling, the
    source of the expected error) once."""
    flow.start("Data quality")
    rows, calibrations, sentences = [], {}, {}
    for q in report["quality"]:
        expected = q["expected_angle_error"]
        rows.append([str(q["trial_id"]), (q["marker_set"] or {}).get("kind", "not recorded"),
                     q["kinematics_marker_set"], _percent(q["reconstructed_share"]), _percent(q["share_uncovered"]),
                     f"{_fmt(q['ik_residual_mean_mm'], 1)} / {_fmt(q['ik_residual_max_mm'], 1)}", q["scaling"],
                     str(q["calibration"]["id"]),
                     "not measured" if expected is None else f"{expected['mean_rmse_deg']:.2f}°"])
        calibrations[q["calibration"]["id"]] = q["calibration"]
        if q["marker_set"]:
            sentences.setdefault(f"Markers ({q['marker_set']['kind']}): {q['marker_set']['reason']}", None)
        sentences.setdefault(f"Scaling ({q['scaling']}): {q['scaling_description']}", None)
        if expected:
            sentences.setdefault(f"Expected error of the angles: mean RMSE against marker-based IK, "
                                 f"{expected['source']}.", None)
    simulated = [str(q["trial_id"]) for q in report["quality"] if q["simulated"]]
    if simulated:
        sentences.setdefault(f"SIMULATED data: trial{'s' if len(simulated) > 1 else ''} {', '.join(simulated)} "
                             f"{'are' if len(simulated) > 1 else 'is'} simulated, not recorded.", None)
    flow.table([("Trial", 0), ("Markers", 0.06), ("IK set", 0.18), ("Reconstructed", 0.27),
                ("Outside calib.", 0.40), ("IK residual (mm)", 0.53), ("Scaling", 0.685), ("Calib.", 0.82),
                ("Angle error", 0.89)], rows)
    flow.heading("Calibrations used")
    flow.table([("Calibration", 0), ("Method", 0.16), ("Status", 0.32), ("Reprojection RMS", 0.48),
                ("Held-out wand error", 0.68)],
               [[str(c["id"]), c["method"], c["status"],
                 "not recorded" if c["reprojection_rms_px"] is None else f"{c['reprojection_rms_px']:.2f} px",
                 "not recorded" if c["held_out_error_mm"] is None else f"{c['held_out_error_mm']:.1f} mm"]
                for c in calibrations.values()])
    flow.space()
    for sentence in sentences:
        flow.paragraph(sentence, size=7, width=130)
    flow.heading("Notes")
    for note in report["notes"]:
        flow.paragraph(note, size=7, width=130)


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
    grid = page.figure.add_gridspec(rows, 2, left=0.1, right=0.95, top=_TOP - 0.04, bottom=0.15,
                                    hspace=0.6, wspace=0.28)
    for i, curve in enumerate(curves):
        axes = page.figure.add_subplot(grid[i // 2, i % 2])
        bands = ([curve["reference_band"]] if curve["reference_band"] is not None
                 else list(curve["reference_band_by_side"].values()))
        for band in bands:
            cycle = np.arange(len(band["mean_deg"]))
            mean, sd = np.asarray(band["mean_deg"]), np.asarray(band["sd_deg"])
            axes.fill_between(cycle, mean - sd, mean + sd, color=_BAND_COLOUR, alpha=0.6 / len(bands), lw=0,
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
    labelled = dict(zip(*reversed(page.figure.axes[0].get_legend_handles_labels()), strict=True))
    page.figure.legend(list(labelled.values()), list(labelled), loc="lower center", ncol=min(5, len(labelled)),
                       frameon=False, bbox_to_anchor=(0.5, 0.085))
    page.y = 0.075
    for line in textwrap.wrap("Solid: this session, shaded ± SD; dashed: the compared session; grey: the lab's "
                              "reference band (pelvis: each side's band, lighter). "
                              + report["reference_group"]["note"], 140):
        page.line(line, 7)
        page.y -= _LINE * 7 / 8
    return page


def _pages(report: dict[str, Any]) -> list[_Page]:
    """The summary, the curves (eight a page) and the data quality, each with its footer (under ``_RC``)."""
    pages: list[_Page] = []
    flow = _Flow(report, pages)
    _summary(flow, report)
    curves = report["curves"]
    pages += [_curve_page(report, curves[i:i + _CURVES_PER_PAGE]) for i in range(0, len(curves), _CURVES_PER_PAGE)]
    _quality(flow, report)
    generated = str(report["generated_at"])[:16].replace("T", " ") + " UTC"
    for number, page in enumerate(pages, start=1):
        page.footer(number, len(pages), generated)
    return pages


def report_pdf(report: dict[str, Any]) -> bytes:
    """The report document (``SessionReportOut`` as JSON) as PDF bytes."""
    with matplotlib.rc_context(_RC):
        buffer = io.BytesIO()
        with PdfPages(buffer, metadata={"Title": f"Gait report, subject {report['subject']['code']}, "
                                                 f"session {report['session']['date']}",
                                        "Subject": f"{report['lab']['name']}", "Creator": "anatomocap"}) as pdf:
            for page in _pages(report):
                pdf.savefig(page.figure)
        return buffer.getvalue()


def report_page_images(report: dict[str, Any], dpi: int = 110) -> list[bytes]:
    """The same pages as PNG images (Agg, the same drawing; fonts: DejaVu Sans for the PDF's Helvetica, which
    is wider, so what fits here fits in the PDF): for looking at the layout where no PDF rasteriser is
    installed (``benchmarks.report --pages``)."""
    images = []
    with matplotlib.rc_context(_RC):
        for page in _pages(report):
            buffer = io.BytesIO()
            page.figure.savefig(buffer, format="png", dpi=dpi)
            images.append(buffer.getvalue())
    return images
