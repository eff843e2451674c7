/**
 * What the static check measured (the summary's `static`, issue 29), shaped for the kinematics page's table:
 * the posture read from the static trial's markers before IK (`measured_deg`), the pose OpenSim solved
 * (`solved_deg`), the pelvis's marker widths of the static against the trial (`pelvis_widths_mm`) and the
 * static's length, each beside the limit its warning uses (`static.limits`). A value is flagged beyond its
 * limit where the summary's warnings name it, so the table and the warnings never disagree.
 */
import type { KinematicsDocument } from "../../api/types";

type StaticDocument = KinematicsDocument["static"];
type Warning = KinematicsDocument["warnings"][number];

/** The joints measured, in the order shown, with their names for people (sign: + flexion / dorsiflexion). */
export const POSTURE_JOINTS = [
  ["hip_flexion", "Hip flexion"], ["knee_angle", "Knee flexion"], ["ankle_angle", "Ankle dorsiflexion"],
] as const;

/** One side of one joint: the angle measured from the markers, the solved one, and whether a warning names it. */
export interface SideAngle { measuredDeg: number | null; solvedDeg: number | null; beyond: boolean }

export interface PostureRow { joint: string; label: string; limitDeg: number | null; right: SideAngle; left: SideAngle }

export interface PelvisRow {
  width: string; staticMm: number | null; trialMm: number | null; differenceMm: number | null; limitMm: number | null;
  beyond: boolean;
}

export interface StaticCheck {
  /** The static's length (last frame's time less the first's), seconds, against the least length. */
  durationS: number; minDurationS: number | null; tooShort: boolean;
  posture: PostureRow[] | null;
  pelvis: PelvisRow[] | null;
}

/**
 * The static check of a summary whose model was scaled from a static trial or a standing window; null for a
 * model scaled from the dynamic trial (no static pose to check). Limits are null for summaries written before
 * `static.limits` existed; a warning's own limit is used where it gives one.
 */
export function staticCheck(pose: StaticDocument, warnings: Warning[] | null | undefined): StaticCheck | null {
  if (pose.source === "dynamic-trial") return null;
  const found = warnings ?? [];
  const limits = pose.limits ?? null;
  const measuredWarning = (coordinate: string) =>
    found.find((w) => w.type === "bent-static" && w.source === "measured" && w.coordinate === coordinate);
  const short = found.find((w) => w.type === "static-too-short");
  const side = (joint: string, suffix: string): SideAngle => ({
    measuredDeg: pose.measured_deg?.[`${joint}${suffix}`] ?? null,
    solvedDeg: pose.solved_deg?.[`${joint}${suffix}`] ?? null,
    beyond: measuredWarning(`${joint}${suffix}`) !== undefined,
  });
  const posture = pose.measured_deg
    ? POSTURE_JOINTS.map(([joint, label]) => ({
        joint, label,
        limitDeg: limits?.posture_deg[joint] ?? measuredWarning(`${joint}_r`)?.limit_deg ?? measuredWarning(`${joint}_l`)?.limit_deg ?? null,
        right: side(joint, "_r"), left: side(joint, "_l"),
      }))
    : null;
  const widths = pose.pelvis_widths_mm;
  const pelvis = widths
    ? Object.keys(widths.static ?? {}).map((width) => {
        const staticMm = widths.static?.[width] ?? null;
        const trialMm = widths.trial?.[width] ?? null;
        const warning = found.find((w) => w.type === "static-markers-differ" && w.marker === width);
        return {
          width, staticMm, trialMm,
          differenceMm: staticMm !== null && trialMm !== null ? staticMm - trialMm : null,
          limitMm: limits?.pelvis_mismatch_mm ?? warning?.limit_mm ?? null,
          beyond: warning !== undefined,
        };
      })
    : null;
  return {
    durationS: pose.end_s - pose.start_s,
    // Only a static trial's length is checked: a standing window's is the configuration's (standing_window_s).
    minDurationS: pose.source === "static-trial" ? (limits?.min_duration_s ?? short?.limit_s ?? null) : null,
    tooShort: short !== undefined,
    posture, pelvis,
  };
}

/** A signed figure with its sign always written (“+12.3”, “−4.0”), or “—”. */
export function signedText(value: number | null, digits = 1): string {
  if (value === null || !Number.isFinite(value)) return "—";
  const text = Math.abs(value).toFixed(digits);
  return Number(text) === 0 ? text : `${value > 0 ? "+" : "−"}${text}`;
}
