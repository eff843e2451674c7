/**
 * The shaping of the kinematics summary (`GET /trials/{id}/kinematics`, `anatomocap-kinematics` version 1,
 * issue 13; its type is generated, `KinematicsDocument`) for charts: joint angles over time, and the
 * normalised gait cycle per side (its bands: `components/charts/cycleBands.ts`), labels and figures as text.
 */
import type { KinematicsDocument, SideCurves } from "../../api/types";

/** A coordinate's name for people: `knee_angle_r` → `knee angle (right)`. */
export function coordinateLabel(name: string): string {
  const side = name.endsWith("_r") ? " (right)" : name.endsWith("_l") ? " (left)" : "";
  return `${(side ? name.slice(0, -2) : name).replaceAll("_", " ")}${side}`;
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

/** What the kinematics did to face the trial along the model's forward axis (the summary's `heading`), or "". */
export function headingText(heading: KinematicsDocument["heading"]): string {
  if (!heading || heading.source === "none") {
    return heading ? "The trial faces both ways (a walk there and back), so it was not turned: the pelvis angles keep the lab’s axes. " : "";
  }
  const how = heading.source === "travel" ? `its pelvis’s travel of ${heading.travel_m.toFixed(1)} m` : "its pelvis’s facing";
  return `The trial was turned ${heading.rotation_deg.toFixed(0)}° about the vertical before scaling and IK, from ${how}, so that the pelvis angles are relative to its direction of progression; the motion and the markers IK solved (.mot, .trc) are in those turned axes. `;
}
