/**
 * The shaping of a session report (`GET /sessions/{id}/report`, `anatomocap-session-report` version 1, issue
 * 33; its type is generated, `SessionReport`) for the page: the curves in report order and as chart series (a
 * session's right and left mean ± 1 SD, the lab's reference band, another visit overlaid), the differences
 * between two visits against the minimal detectable change, the trials a clinician may leave out, and a
 * subject's sessions over time (walking speed, cadence, knee range of motion). Angles in degrees, parameters
 * in the unit each names.
 */
import type { CurveSet, ParameterDifference, ParameterRow, ReportTrial, SessionRecord, SessionReport } from "../../api/types";
import { bandSeries, meanSeries } from "../../components/charts/cycleBands";

export type Side = "right" | "left";
export const SIDES: readonly Side[] = ["right", "left"];
export const SIDE_COLORS: Record<Side, string> = { right: "#1f77b4", left: "#d62728" };
/** The lab's reference band: grey where both sides are pooled, tinted by side where they are apart (the pelvis). */
const REFERENCE_COLORS = { both: "#6b7785", right: "#7f95ad", left: "#ad7f7f" };

const JOINT_ORDER = ["pelvis", "hip", "knee", "ankle"];
const PLANE_ORDER = ["sagittal", "frontal", "transverse"];

/** The curves joint by joint (pelvis, hip, knee, ankle), each joint's planes in order (sagittal, frontal, transverse). */
export function orderedCurves(curves: CurveSet[]): CurveSet[] {
  const rank = (c: CurveSet) => JOINT_ORDER.indexOf(c.joint) * PLANE_ORDER.length + PLANE_ORDER.indexOf(c.plane);
  return [...curves].sort((a, b) => rank(a) - rank(b));
}

/** A curve's title: its label with the plane (“Hip flexion, sagittal plane”). */
export function curveTitle(curve: CurveSet): string {
  return `${curve.label}, ${curve.plane} plane`;
}

/** "3 cycles", "1 cycle". */
export function cyclesText(cycles: number): string {
  return `${cycles} ${cycles === 1 ? "cycle" : "cycles"}`;
}

/** "1 session", "3 sessions". */
export function sessionsText(sessions: number): string {
  return `${sessions} ${sessions === 1 ? "session" : "sessions"}`;
}

/**
 * The lab's reference bands of a coordinate, each with its name and colour: one of both sides pooled (hip, knee,
 * ankle), or one a side (the pelvis, whose right and left cycles are one signal cut at each side's heel strikes).
 */
export function referenceBands(curve: CurveSet): { label: string; band: NonNullable<CurveSet["reference_band"]>; color: string }[] {
  if (curve.reference_band) {
    return [{ label: `lab reference (${sessionsText(curve.reference_band.sessions)})`, band: curve.reference_band, color: REFERENCE_COLORS.both }];
  }
  return SIDES.flatMap((side) => {
    const band = curve.reference_band_by_side?.[side];
    return band ? [{ label: `lab reference, ${side} (${sessionsText(band.sessions)})`, band, color: REFERENCE_COLORS[side] }] : [];
  });
}

/**
 * ECharts series of one coordinate: the lab's reference band (grey, under the rest), this session's right and
 * left mean ± 1 SD, and the other visit's right and left means dashed when one is compared (`other`, named by
 * `otherName`, e.g. its date).
 */
export function curveSeries(curve: CurveSet, other: CurveSet | null, otherName: string | null): object[] {
  const series: object[] = [];
  for (const { label, band, color } of referenceBands(curve)) {
    series.push(...bandSeries(label, band, { color, opacity: 0.25, meanLine: { width: 1, type: "dotted" } }));
  }
  for (const side of SIDES) {
    const mine = curve[side];
    if (mine) series.push(...bandSeries(`${side} (${cyclesText(mine.cycles)})`, mine, { color: SIDE_COLORS[side] }));
  }
  for (const side of SIDES) {
    const theirs = other?.[side];
    if (theirs) series.push(meanSeries(`${otherName ?? "other session"}, ${side}`, theirs, { color: SIDE_COLORS[side], meanLine: { type: "dashed", width: 1.5 } }));
  }
  return series;
}

/** The other visit's curve of the same coordinate, or null where it has none. */
export function matchingCurve(curves: CurveSet[] | undefined, coordinate: string): CurveSet | null {
  return curves?.find((c) => c.coordinate === coordinate) ?? null;
}

/** Decimals a figure in `unit` is shown with: centimetres for lengths, hundredths of a second, tenths otherwise. */
export function digitsOf(unit: string): number {
  return ["m", "s", "m/s"].includes(unit) ? 2 : 1;
}

/**
 * A parameter's name with its unit once: “Walking speed (m/s)”, “Stance (% of the gait cycle)”; a label with a
 * bracket already names its unit.
 */
export function parameterTitle(row: { label: string; unit: string }): string {
  if (!row.unit || /\(.*\)/.test(row.label)) return row.label;
  return `${row.label} (${row.unit === "%" ? "% of the gait cycle" : row.unit})`;
}

/** A signed figure: “+0.08”, “−1.2”, “0.00”; a dash for null. */
export function signedText(value: number | null, digits: number): string {
  if (value === null || !Number.isFinite(value)) return "—";
  const text = Math.abs(value).toFixed(digits);
  if (Number(text) === 0) return text;
  return `${value > 0 ? "+" : "−"}${text}`;
}

/** The symmetry index as text, “+3.1 %” (right larger), or a dash where a side has no value. */
export function symmetryText(row: ParameterRow): string {
  const value = row.symmetry_index_percent;
  return value === null ? "—" : `${signedText(value, 1)} %`;
}

/** One parameter of two visits, right and left: its differences. */
export interface DifferenceRow {
  name: string;
  title: string;
  unit: string;
  sides: Partial<Record<Side, ParameterDifference>>;
}

/** The differences grouped per parameter in the report's order of parameters (`rows`), sides right then left. */
export function differenceRows(differences: ParameterDifference[], rows: ParameterRow[]): DifferenceRow[] {
  return rows
    .map((row) => {
      const sides: Partial<Record<Side, ParameterDifference>> = {};
      for (const d of differences) if (d.name === row.name) sides[d.side] = d;
      return { name: row.name, title: parameterTitle(row), unit: row.unit, sides };
    })
    .filter((row) => Object.keys(row.sides).length > 0);
}

/**
 * Whether a difference is larger than what the measurement resolves, in words: “beyond the MDC (0.06)”, “within
 * the MDC (0.06)”, or why it cannot be told (no value on a side, no minimal detectable change).
 */
export function mdcVerdict(d: ParameterDifference): string {
  if (d.difference === null) return "not measured in both sessions";
  if (d.mdc === null || d.exceeds_mdc === null) return "no minimal detectable change to compare with";
  const mdc = d.mdc.toFixed(digitsOf(d.unit));
  return d.exceeds_mdc ? `beyond the MDC (${mdc} ${d.unit})` : `within the MDC (${mdc} ${d.unit})`;
}

/** A trial's part in the report, for people. */
export function trialStatusText(status: ReportTrial["status"]): string {
  switch (status) {
    case "used": return "used";
    case "left-out": return "left out";
    case "static": return "static pose (scales the model)";
    case "not-processed": return "no joint angles yet";
    case "not-a-walk": return "no complete gait cycle";
  }
}

/** The trials a clinician may leave out or put back: walks with joint angles. */
export function canLeaveOut(trial: ReportTrial): boolean {
  return trial.status === "used" || trial.status === "left-out";
}

/**
 * The left-out list after leaving `trialId` out or putting it back (the API's list replaces the stored one).
 * Null where that would leave the report without a walk: the last walk used cannot be left out.
 */
export function toggledLeftOut(trials: ReportTrial[], trialId: number): number[] | null {
  const leftOut = trials.filter((t) => t.left_out).map((t) => t.id);
  if (leftOut.includes(trialId)) return leftOut.filter((id) => id !== trialId);
  const used = trials.filter((t) => t.status === "used");
  if (used.length <= 1 && used.some((t) => t.id === trialId)) return null;
  return [...leftOut, trialId];
}

/**
 * Whether a session without a report may have had its walks left out: nothing waits for processing
 * (`toProcess` empty) and one of its walking trials is processed (the API's trial list does not say which
 * trials the report leaves out).
 */
export function walksMayBeLeftOut(trials: { kind: string; status: string }[], toProcess: number[]): boolean {
  return toProcess.length === 0 && trials.some((t) => t.kind === "dynamic" && t.status === "processed");
}

/** The sessions “Compare with…” offers: the subject's others, the latest first, as select options. */
export function compareChoices(sessions: SessionRecord[], sessionId: number): { value: string; label: string }[] {
  return sessions
    .filter((s) => s.id !== sessionId)
    .sort((a, b) => b.date.localeCompare(a.date) || b.id - a.id)
    .map((s) => ({ value: String(s.id), label: `${s.date}${s.condition ? ` — ${s.condition}` : ""}` }));
}

/** A session's name in a legend or a column: its date, with its condition where it has one. */
export function sessionName(session: { date: string; condition: string }): string {
  return session.condition ? `${session.date} (${session.condition})` : session.date;
}

/** The subject in a line: “Subject S-12 · 42 years · 1.72 m · 70 kg”, leaving out what is not recorded. */
export function subjectLine(subject: SessionReport["subject"]): string {
  const parts = [`Subject ${subject.code}`];
  if (subject.age_years !== null) parts.push(`${subject.age_years} years`);
  if (subject.sex) parts.push(subject.sex);
  if (subject.height_m !== null) parts.push(`${subject.height_m.toFixed(2)} m`);
  if (subject.mass_kg !== null) parts.push(`${subject.mass_kg.toFixed(1)} kg`);
  return parts.join(" · ");
}

/** A share (0..1) as a percentage, “97.5 %”, or a dash. */
export function shareText(share: number | null | undefined): string {
  return share === null || share === undefined ? "—" : `${(100 * share).toFixed(1)} %`;
}

/** The range of motion of a side's mean curve of `coordinate` (max − min, degrees); null without the curve. */
export function rangeOfMotionDeg(curves: CurveSet[], coordinate: string, side: Side): number | null {
  const values = (matchingCurve(curves, coordinate)?.[side]?.mean_deg ?? []).filter((v): v is number => typeof v === "number" && Number.isFinite(v));
  return values.length === 0 ? null : Math.max(...values) - Math.min(...values);
}

/** What the subject's trend follows per session and side. */
export const TREND_METRICS = [
  { key: "speed", title: "Walking speed", unit: "m/s", digits: 2 },
  { key: "cadence", title: "Cadence", unit: "steps/min", digits: 1 },
  { key: "knee", title: "Knee range of motion", unit: "°", digits: 1 },
] as const;
export type TrendMetric = (typeof TREND_METRICS)[number]["key"];

/** One session of the trend: its figures per side (null where not measured), or none without a report. */
export interface TrendPoint {
  session: SessionRecord;
  /** Null where the session has no report yet (no walk with joint angles). */
  values: Record<TrendMetric, Record<Side, number | null>> | null;
}

const parameterMean = (report: SessionReport, name: string, side: Side) =>
  report.parameters.find((p) => p.name === name)?.[side]?.mean ?? null;

/** The subject's sessions in date order with their walking speed, cadence and knee range of motion per side. */
export function trendPoints(entries: { session: SessionRecord; report: SessionReport | null }[]): TrendPoint[] {
  const bySide = (f: (side: Side) => number | null) => ({ right: f("right"), left: f("left") });
  return [...entries]
    .sort((a, b) => a.session.date.localeCompare(b.session.date) || a.session.id - b.session.id)
    .map(({ session, report }) => ({
      session,
      values: report && {
        speed: bySide((side) => parameterMean(report, "speed_m_s", side)),
        cadence: bySide((side) => parameterMean(report, "cadence_steps_per_min", side)),
        knee: bySide((side) => rangeOfMotionDeg(report.curves, "knee_angle", side)),
      },
    }));
}

/** A metric's chart points per side, [date, value], over the sessions that have one. */
export function trendLine(points: TrendPoint[], metric: TrendMetric, side: Side): [string, number][] {
  return points.flatMap((p) => {
    const v = p.values?.[metric][side];
    return v === null || v === undefined ? [] : [[p.session.date, v] as [string, number]];
  });
}
