/**
 * The shaping of the kinematics summary (`GET /trials/{id}/kinematics`, `anatomocap-kinematics` version 1,
 * issue 13; its type is generated, `KinematicsDocument`) for charts: joint angles over time, and the
 * normalised gait cycle (0–100 %) per side as a mean with a ±1 SD band, beside the ground truth when the
 * trial has one.
 */
import type { CycleCurve, KinematicsDocument, SideCurves, Stat } from "../../api/types";

/** Percent of the gait cycle at each of the curves' samples (101 samples: 0, 1, …, 100). */
export function cyclePercent(samples: number): number[] {
  return Array.from({ length: samples }, (_, i) => (samples > 1 ? (100 * i) / (samples - 1) : 0));
}

/**
 * A side's curve as chart series: [percent, mean], and the ±1 SD band as a lower edge and a band height
 * (stacked: lower + height = upper). Samples that are not finite are null (a gap).
 */
export function cycleBand(curve: CycleCurve): { mean: [number, number | null][]; lower: [number, number | null][]; height: [number, number | null][] } {
  const x = cyclePercent(curve.mean_deg.length);
  const finite = (v: number | null | undefined): v is number => typeof v === "number" && Number.isFinite(v);
  return {
    mean: x.map((p, i) => [p, finite(curve.mean_deg[i]) ? curve.mean_deg[i] : null]),
    lower: x.map((p, i) => [p, finite(curve.mean_deg[i]) && finite(curve.sd_deg[i]) ? curve.mean_deg[i] - curve.sd_deg[i] : null]),
    height: x.map((p, i) => [p, finite(curve.sd_deg[i]) && finite(curve.mean_deg[i]) ? 2 * curve.sd_deg[i] : null]),
  };
}

/**
 * ECharts series of one side's cycle: its −1 SD edge (invisible), the 2 SD band stacked on it (shaded) and the
 * mean. The stack adds whatever the signs (`stackStrategy: "all"`): ECharts' default ("samesign") draws a band
 * whose lower edge is negative from zero instead.
 */
export function bandSeries(side: "right" | "left", curve: CycleCurve, color: string): object[] {
  const band = cycleBand(curve);
  const stacked = { stack: `sd-${side}`, stackStrategy: "all", symbol: "none", lineStyle: { opacity: 0 }, tooltip: { show: false }, silent: true };
  const label = `${side} (${curve.cycles} cycles)`;
  return [
    { name: `${label} −1 SD`, type: "line", data: band.lower, ...stacked },
    { name: `${label} ±1 SD`, type: "line", data: band.height, ...stacked, areaStyle: { color, opacity: 0.18 } },
    { name: label, type: "line", data: band.mean, symbol: "none", color, lineStyle: { width: 2 } },
  ];
}

/** A coordinate's name for people: `knee_angle_r` → `knee angle (right)`. */
export function coordinateLabel(name: string): string {
  const side = name.endsWith("_r") ? " (right)" : name.endsWith("_l") ? " (left)" : "";
  return `${(side ? name.slice(0, -2) : name).replaceAll("_", " ")}${side}`;
}

/** A spatiotemporal figure as text: `mean ± sd (n)`, a plain number, or a dash. */
export function statText(value: Stat | number | null | undefined, digits = 2): string {
  if (value === null || value === undefined) return "—";
  if (typeof value === "number") return value.toFixed(digits);
  return `${value.mean.toFixed(digits)} ± ${value.sd.toFixed(digits)} (n = ${value.n})`;
}

/** Names for people of the spatiotemporal parameters, each with its unit written once. */
const PARAMETER_LABELS: Record<string, string> = {
  cycles: "Cycles", stride_time_s: "Stride time (s)", cadence_steps_per_min: "Cadence (steps/min)",
  speed_m_s: "Walking speed (m/s)", stride_length_m: "Stride length (m)", step_length_m: "Step length (m)",
  stance_share_percent: "Stance (% of the cycle)",
};

/** A spatiotemporal parameter's name for people: `speed_m_s` → `Walking speed (m/s)`. */
export function parameterLabel(key: string): string {
  return PARAMETER_LABELS[key] ?? key.replaceAll("_", " ");
}

/** The coordinate whose value depends on where the lab's axes point: the pelvis's heading. */
export const HEADING_COORDINATE = "pelvis_rotation";

/**
 * The walking direction as the pelvis's mean heading (degrees): the circular mean of the finite values of
 * `pelvis_rotation` over the trial, so that −179° and 179° average to 180°, not 0°. Null without values.
 */
export function headingOffsetDeg(values: ArrayLike<number | null>): number | null {
  let sin = 0;
  let cos = 0;
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    if (v === null || !Number.isFinite(v)) continue;
    sin += Math.sin((v * Math.PI) / 180);
    cos += Math.cos((v * Math.PI) / 180);
  }
  return sin === 0 && cos === 0 ? null : (Math.atan2(sin, cos) * 180) / Math.PI;
}

/** `value_deg − offset_deg` wrapped to (−180°, 180°]; null stays null. */
export function relativeDeg(value: number | null, offsetDeg: number): number | null {
  if (value === null || !Number.isFinite(value)) return value;
  const d = (((value - offsetDeg) % 360) + 540) % 360 - 180;
  return d === -180 ? 180 : d;
}

/** The most complete gait cycles either side of any curve has (0: none, so no curve can be drawn). */
export function cycleCount(curves: Record<string, SideCurves>): number {
  let most = 0;
  for (const sides of Object.values(curves)) {
    for (const side of ["right", "left"] as const) most = Math.max(most, sides[side]?.cycles ?? 0);
  }
  return most;
}

/**
 * Why a walk has no cycle curves, in a sentence: a cycle runs from one heel strike to the next of the same
 * foot, and the heel strikes found are named per side (a short trial often has one).
 */
export function noCycleSentence(events: KinematicsDocument["gait"]["events"]): string {
  const found = events
    ? (["right", "left"] as const).map((side) => {
        const strikes = events[side].heel_strike_s;
        const at = strikes.length > 0 ? ` (at ${strikes.map((t) => `${t.toFixed(2)} s`).join(", ")})` : "";
        return `${strikes.length} ${side}${at}`;
      }).join(", ")
    : "none";
  return `No complete gait cycle in this trial: a cycle runs from one heel strike to the next of the same foot, and the heel strikes found are ${found}. The joint angles over time are below.`;
}

type ExpectedError = KinematicsDocument["expected_error"];

/**
 * A coordinate's expected error against marker-based IK, "RMSE / mean offset" in degrees ("2.8 / −1.9"), or
 * "—" where the benchmark did not measure it (or a summary from before the figures existed).
 */
export function expectedErrorText(error: ExpectedError | undefined, name: string): string {
  const entry = error?.per_coordinate[name];
  if (!entry) return "—";
  const offset = entry.bias_deg.toFixed(1).replace("-", "−");
  return `${entry.rmse_deg.toFixed(1)} / ${entry.bias_deg >= 0 ? "+" : ""}${offset}`;
}

/** Where the expected errors come from, in sentences (or why there are none). */
export function expectedErrorSource(error: ExpectedError | undefined): string {
  if (!error) return "No expected error was recorded with these angles: process the trial again to get it.";
  if (!error.measured) return error.note;
  return `Expected error of each angle (RMSE / mean offset against marker-based IK, degrees; mean RMSE ${error.mean_rmse_deg?.toFixed(1)}°), `
    + `measured with ${error.method} triangulation: ${error.source}. ${error.note}`;
}
