/**
 * What the processing dialog offers, in words a clinician reads (no route or stage names): the parts of
 * the processing, their defaults for a subject, the request body they make (`ProcessIn`), and the sentences
 * for what cannot run and for a job that failed.
 */
import { nextStep } from "../../api/nextSteps";
import type { Problem } from "../../api/problem";
import type { components } from "../../api/schema";

/** The fields of the process request the dialog sets (the others keep the service's defaults). */
export type ProcessBody = Pick<Partial<components["schemas"]["ProcessIn"]>, "stages" | "method" | "detector" | "augmenter" | "augment" | "sync">;
type Stage = NonNullable<ProcessBody["stages"]>[number];
export type Method = NonNullable<ProcessBody["method"]>;

/** The optional parts, in pipeline order; 2D keypoints and 3D markers always run. */
export const PARTS = ["augment", "joint_centres", "report", "export", "kinematics"] as const;
export type Part = (typeof PARTS)[number];

const LABELS: Record<string, string> = {
  detect: "2D keypoints",
  triangulate: "3D markers",
  augment: "Anatomical markers",
  joint_centres: "Joint centres",
  report: "Quality report",
  export: "Files to download",
  kinematics: "Joint angles",
  calibrate: "Calibration",
};

/** What each part gives, shown beside its checkbox. */
export const PART_NOTES: Record<Part, string> = {
  augment: "the anatomical markers estimated from the detected keypoints (height and mass needed)",
  joint_centres: "hip, knee, ankle and other joint centres",
  report: "how well the cameras agree, frame by frame",
  export: "marker files (TRC, C3D and others)",
  kinematics: "joint angles over time and a gait summary (height and mass needed)",
};

export const METHODS: { value: Method; label: string }[] = [
  { value: "strategic", label: "Best cameras for each marker" },
  { value: "weighted", label: "All cameras, weighted by confidence" },
  { value: "temporal", label: "Smoothed over time" },
];

/**
 * The service's default triangulation method, read from its OpenAPI document (`ProcessIn.method`'s
 * default), so that the dialog never states a default of its own; null while unknown.
 */
export function methodDefault(openapi: unknown): Method | null {
  const value = (openapi as { components?: { schemas?: { ProcessIn?: { properties?: { method?: { default?: unknown } } } } } } | undefined)
    ?.components?.schemas?.ProcessIn?.properties?.method?.default;
  return METHODS.some((m) => m.value === value) ? (value as Method) : null;
}

/** The method choices, the service's default named (or, while it is unknown, a choice of "the default"). */
export function methodOptions(serviceDefault: Method | null): { value: string; label: string }[] {
  const options = METHODS.map((m) => (m.value === serviceDefault ? { ...m, label: `${m.label} (default)` } : m));
  return serviceDefault ? options : [{ value: "", label: "The service's default" }, ...options];
}

/** A stage's name for people ("kinematics" → "Joint angles"). */
export function stageLabel(stage: string | null | undefined): string {
  if (!stage) return "Processing";
  return LABELS[stage] ?? stage.replace(/_/g, " ").replace(/^./, (c) => c.toUpperCase());
}

export interface Measures {
  height_m: number | null;
  mass_kg: number | null;
}

export const hasMeasures = (subject: Measures | undefined): boolean =>
  subject !== undefined && subject.height_m !== null && subject.mass_kg !== null;

export interface ProcessChoice {
  parts: Record<Part, boolean>;
  /** null: the service's default (the request leaves the method out). */
  method: Method | null;
  /** `mediapipe` or `model:<id>`. */
  detector: string;
  /** `default`, `opencap` or `model:<id>`. */
  augmenter: string;
}

/** The defaults: every part but joint angles, and joint angles too when the subject has height and mass. */
export function defaultChoice(subject: Measures | undefined): ProcessChoice {
  return {
    parts: { augment: true, joint_centres: true, report: true, export: true, kinematics: hasMeasures(subject) },
    method: null,
    detector: "mediapipe",
    augmenter: "default",
  };
}

/** Why a part cannot run for this subject, and what to do (null when it can). */
export function cannotRun(part: Part, subject: Measures | undefined): string | null {
  if (part === "kinematics" && !hasMeasures(subject)) return "Enter the subject's height and mass to get joint angles.";
  return null;
}

/** A sentence for the parts chosen that will not give their result, shown before the job starts. */
export function choiceNotes(choice: ProcessChoice, subject: Measures | undefined): string[] {
  const notes: string[] = [];
  if (choice.parts.augment && !hasMeasures(subject)) {
    notes.push("Without the subject's height and mass, the markers stay the detected keypoints (no anatomical markers).");
  }
  if (choice.parts.kinematics && !choice.parts.augment) notes.push("Joint angles need the anatomical markers: they are made too.");
  return notes;
}

/** The process request for a choice (joint angles bring the anatomical markers they are computed from). */
export function processBody(choice: ProcessChoice): ProcessBody {
  const parts = { ...choice.parts, augment: choice.parts.augment || choice.parts.kinematics };
  const stages: Stage[] = ["triangulate", ...PARTS.filter((part) => parts[part])];
  return { stages, ...(choice.method ? { method: choice.method } : {}), detector: choice.detector,
           augmenter: choice.augmenter, augment: parts.augment ? "auto" : "no" };
}

/** "cam02", "cam02 and cam03", "cam02, cam03 and cam04". */
export function listWords(names: readonly string[]): string {
  return names.length <= 1 ? names.join("") : `${names.slice(0, -1).join(", ")} and ${names[names.length - 1]}`;
}

/** Why the trial cannot be processed yet (null once every camera has its input). */
export function missingInputs(missingCameras: readonly string[], total: number): string | null {
  if (missingCameras.length === 0) return null;
  if (missingCameras.length === total) return "Upload one video per camera, or the 2D detections, to process the trial.";
  const plural = missingCameras.length > 1 ? "s" : "";
  return `Still missing the video${plural} of ${listWords(missingCameras)} (${total - missingCameras.length} of ${total} uploaded): upload ${missingCameras.length > 1 ? "them" : "it"}, or the 2D detections, to process the trial.`;
}

export type FailureProblem = Partial<Problem>;

/**
 * "Joint angles failed: joint angles need the subject's mass (kg), which is not recorded. Enter the subject's
 * mass (kg) on the subject's page, then process the trial again." for a job's failed stage.
 */
export function failureSentence(stage: string | null | undefined, problem: FailureProblem | null | undefined): string {
  const next = problem ? nextStep(problem) : null;
  return `${stageLabel(stage)} failed: ${failureReason(problem)}${next ? ` ${next}` : ""}`;
}

function failureReason(problem: FailureProblem | null | undefined): string {
  const reason = (problem?.detail || problem?.title || "no reason was recorded").trim();
  // The detail is a sentence of its own: lower-cased after the colon, unless its first word is a name ("OpenCV").
  const lowered = reason.replace(/^[A-Z](?=[a-z]*\b)/, (c) => c.toLowerCase());
  return /[.!?]$/.test(lowered) ? lowered : `${lowered}.`;
}
