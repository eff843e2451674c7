import { describe, expect, it } from "vitest";
import type { CurveSet, ParameterDifference, ParameterRow, ReportTrial, SessionRecord, SessionReport } from "../../api/types";
import { legendNames } from "../../components/charts/cycleBands";
import {
  compareChoices, curveSeries, differenceRows, matchingCurve, mdcVerdict, orderedCurves, parameterTitle, rangeOfMotionDeg, referenceBands,
  signedText, subjectLine, symmetryText, toggledLeftOut, trendLine, trendPoints, walksMayBeLeftOut,
} from "./reportData";

/** A curve of 101 samples: `f(percent)` as the mean, an SD of `sd` throughout. */
const curve = (f: (p: number) => number, cycles: number, sd = 2) =>
  ({ mean_deg: Array.from({ length: 101 }, (_, p) => f(p)), sd_deg: Array(101).fill(sd), cycles });

const knee = (shift = 0, band = true): CurveSet => ({
  coordinate: "knee_angle", label: "Knee flexion", joint: "knee", plane: "sagittal",
  right: curve((p) => shift + 30 + 30 * Math.sin((Math.PI * p) / 50), 4),
  left: curve((p) => shift + 28 + 25 * Math.sin((Math.PI * p) / 50), 3),
  reference_band: band ? { ...curve((p) => 30 + 28 * Math.sin((Math.PI * p) / 50), 40, 5), sessions: 2 } : null,
});
const named = (coordinate: string, joint: CurveSet["joint"], plane: CurveSet["plane"]): CurveSet =>
  ({ ...knee(), coordinate, joint, plane, label: coordinate });

const stat = (mean: number, sd: number, n: number) => ({ mean, sd, n });
const speed: ParameterRow = { name: "speed_m_s", label: "Walking speed", unit: "m/s", right: stat(1.2, 0.05, 4), left: stat(1.18, 0.04, 3), symmetry_index_percent: 1.68 };
const cadence: ParameterRow = { name: "cadence_steps_per_min", label: "Cadence", unit: "steps/min", right: stat(110, 2, 4), left: null, symmetry_index_percent: null };

const trial = (id: number, status: ReportTrial["status"], leftOut = false): ReportTrial =>
  ({ id, name: `walk ${id}`, kind: status === "static" ? "static" : "dynamic", status, left_out: leftOut, reason: null, job_id: null, cycles: { right: 2, left: 2 } });

const session = (id: number, date: string, condition = ""): SessionRecord =>
  ({ id, date, condition, subject_id: 1, subject_code: "S-1", assistive_device: "", notes: "", in_reference_group: false } as unknown as SessionRecord);

describe("curves", () => {
  it("orders joints pelvis → ankle and each joint's planes sagittal → transverse", () => {
    const shuffled = [named("ankle_angle", "ankle", "sagittal"), named("hip_rotation", "hip", "transverse"), named("pelvis_tilt", "pelvis", "sagittal"),
                      named("hip_flexion", "hip", "sagittal"), named("knee_angle", "knee", "sagittal"), named("hip_adduction", "hip", "frontal")];
    expect(orderedCurves(shuffled).map((c) => c.coordinate)).toEqual(["pelvis_tilt", "hip_flexion", "hip_adduction", "hip_rotation", "knee_angle", "ankle_angle"]);
  });

  it("draws the reference band first, then each side's band, then the other visit's means dashed", () => {
    const series = curveSeries(knee(), knee(5, false), "2026-11-02");
    expect(legendNames(series)).toEqual(["lab reference (2 sessions)", "right (4 cycles)", "left (3 cycles)", "2026-11-02, right", "2026-11-02, left"]);
    const dashed = series.filter((s) => (s as { lineStyle?: { type?: string } }).lineStyle?.type === "dashed");
    expect(dashed).toHaveLength(2);
    // The other visit's mean is its own curve (shifted by 5°), not this session's.
    const otherRight = (dashed[0] as { data: [number, number][] }).data;
    expect(otherRight[25][1]).toBeCloseTo(5 + 30 + 30, 9);
  });

  it("draws the pelvis's band a side, where the group's right and left cycles are apart", () => {
    const side = { ...curve((p) => 5 + Math.sin((Math.PI * p) / 50), 30, 1), sessions: 3 };
    const pelvis = { ...named("pelvis_tilt", "pelvis", "sagittal"), reference_band: null, reference_band_by_side: { right: side, left: { ...side, sessions: 2 } } };
    expect(legendNames(curveSeries(pelvis, null, null))).toEqual(["lab reference, right (3 sessions)", "lab reference, left (2 sessions)", "right (4 cycles)", "left (3 cycles)"]);
    expect(referenceBands({ ...pelvis, reference_band_by_side: {} })).toEqual([]);
  });

  it("draws no band where the lab has no reference group, and nothing of a side without cycles", () => {
    const alone = { ...knee(0, false), left: null };
    expect(legendNames(curveSeries(alone, null, null))).toEqual(["right (4 cycles)"]);
  });

  it("finds the other visit's curve by coordinate", () => {
    expect(matchingCurve([named("hip_flexion", "hip", "sagittal"), knee(3)], "knee_angle")?.right?.mean_deg[0]).toBeCloseTo(33, 9);
    expect(matchingCurve([knee()], "pelvis_tilt")).toBeNull();
    expect(matchingCurve(undefined, "knee_angle")).toBeNull();
  });

  it("measures the range of motion of a side's mean curve", () => {
    expect(rangeOfMotionDeg([knee()], "knee_angle", "right")).toBeCloseTo(60, 6);
    expect(rangeOfMotionDeg([knee()], "knee_angle", "left")).toBeCloseTo(50, 6);
    expect(rangeOfMotionDeg([{ ...knee(), left: null }], "knee_angle", "left")).toBeNull();
  });
});

describe("figures as text", () => {
  it("writes a parameter's unit once", () => {
    expect(parameterTitle(speed)).toBe("Walking speed (m/s)");
    expect(parameterTitle({ label: "Stance", unit: "%" })).toBe("Stance (% of the gait cycle)");
    expect(parameterTitle({ label: "Stance (% of the cycle)", unit: "%" })).toBe("Stance (% of the cycle)");
  });

  it("signs differences with a true minus, and none on zero", () => {
    expect(signedText(0.084, 2)).toBe("+0.08");
    expect(signedText(-1.25, 1)).toBe("−1.3");
    expect(signedText(-0.001, 2)).toBe("0.00");
    expect(signedText(null, 2)).toBe("—");
  });

  it("writes the symmetry index, or a dash where a side is missing", () => {
    expect(symmetryText(speed)).toBe("+1.7 %");
    expect(symmetryText(cadence)).toBe("—");
  });

  it("names the subject with what is recorded only", () => {
    const subject = { id: 1, code: "S-1", sex: null, birth_year: 1980, age_years: 46, height_m: 1.724, mass_kg: 70 };
    expect(subjectLine(subject)).toBe("Subject S-1 · 46 years · 1.72 m · 70.0 kg");
    expect(subjectLine({ ...subject, age_years: null, height_m: null, mass_kg: null })).toBe("Subject S-1");
  });
});

describe("two visits", () => {
  const diff = (name: string, side: "right" | "left", difference: number | null, mdc: number | null): ParameterDifference =>
    ({ name, side, unit: name === "speed_m_s" ? "m/s" : "steps/min", this: 1, other: 1, difference, mdc, mdc_source: mdc === null ? "unavailable" : "benchmark",
       exceeds_mdc: difference === null || mdc === null ? null : Math.abs(difference) > mdc });

  it("groups the differences per parameter in the report's order", () => {
    const rows = differenceRows([diff("cadence_steps_per_min", "right", 3, 4), diff("speed_m_s", "left", 0.1, 0.06), diff("speed_m_s", "right", 0.02, 0.06)], [speed, cadence]);
    expect(rows.map((r) => r.name)).toEqual(["speed_m_s", "cadence_steps_per_min"]);
    expect(rows[0].sides.right?.difference).toBe(0.02);
    expect(rows[0].sides.left?.difference).toBe(0.1);
    expect(rows[1].sides.left).toBeUndefined();
  });

  it("says whether a difference is beyond what the measurement resolves, and why it cannot tell", () => {
    expect(mdcVerdict(diff("speed_m_s", "left", 0.1, 0.06))).toBe("beyond the MDC (0.06 m/s)");
    expect(mdcVerdict(diff("speed_m_s", "left", -0.03, 0.06))).toBe("within the MDC (0.06 m/s)");
    expect(mdcVerdict(diff("cadence_steps_per_min", "right", 2, null))).toBe("no minimal detectable change to compare with");
    expect(mdcVerdict(diff("cadence_steps_per_min", "right", null, 4))).toBe("not measured in both sessions");
  });

  it("offers the subject's other sessions, the latest first", () => {
    const choices = compareChoices([session(1, "2026-01-10"), session(2, "2026-06-01", "after surgery"), session(3, "2026-03-05")], 3);
    expect(choices).toEqual([{ value: "2", label: "2026-06-01 — after surgery" }, { value: "1", label: "2026-01-10" }]);
  });
});

describe("leaving trials out", () => {
  const trials = [trial(1, "static"), trial(2, "used"), trial(3, "used"), trial(4, "left-out", true)];

  it("adds a walk to the stored list, or takes it off to put it back", () => {
    expect(toggledLeftOut(trials, 2)).toEqual([4, 2]);
    expect(toggledLeftOut(trials, 4)).toEqual([]);
  });

  it("offers to put the walks back where a session's processed walks give no report", () => {
    const walks = [{ kind: "static", status: "processed" }, { kind: "dynamic", status: "processed" }];
    expect(walksMayBeLeftOut(walks, [])).toBe(true);
    expect(walksMayBeLeftOut(walks, [9])).toBe(false);
    expect(walksMayBeLeftOut([{ kind: "dynamic", status: "ready" }, walks[0]], [])).toBe(false);
  });

  it("keeps the last walk used in the report", () => {
    const last = [trial(2, "used"), trial(4, "left-out", true)];
    expect(toggledLeftOut(last, 2)).toBeNull();
    expect(toggledLeftOut(last, 4)).toEqual([]);
  });
});

describe("the subject's trend", () => {
  const report = (parameters: ParameterRow[], curves: CurveSet[]) => ({ parameters, curves } as unknown as SessionReport);

  it("puts the sessions in date order with their speed, cadence and knee range per side", () => {
    const points = trendPoints([
      { session: session(7, "2026-06-01"), report: report([{ ...speed, right: stat(1.3, 0.1, 4) }], [knee()]) },
      { session: session(5, "2026-01-10"), report: report([speed, cadence], [knee(0, false)]) },
      { session: session(6, "2026-03-05"), report: null },
    ]);
    expect(points.map((p) => p.session.id)).toEqual([5, 6, 7]);
    expect(points[0].values?.speed).toEqual({ right: 1.2, left: 1.18 });
    expect(points[0].values?.cadence).toEqual({ right: 110, left: null });
    expect(points[0].values?.knee.right).toBeCloseTo(60, 6);
    expect(points[1].values).toBeNull();
    expect(points[2].values?.cadence).toEqual({ right: null, left: null });
    expect(trendLine(points, "speed", "right")).toEqual([["2026-01-10", 1.2], ["2026-06-01", 1.3]]);
    expect(trendLine(points, "cadence", "left")).toEqual([]);
  });
});
