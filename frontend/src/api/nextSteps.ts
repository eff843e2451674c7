/**
 * What to do about a problem, in a sentence for the person who met it: one step per problem type (an upload
 * refused, a job failed), the subject's measurements named from the problem's structured fields (`missing`,
 * or `field` with `value`) in words with their units. The one place pages take next steps from (ProblemAlert,
 * a job's failure, the trial's failure sentence).
 */
import { measurementWords } from "./fieldMessages";
import type { Problem } from "./problem";

const STEPS: Record<string, string> = {
  "network-error": "Check the connection; nothing was lost — try again.",
  "not-authenticated": "Sign in again.",
  "session-expired": "Sign in again.",
  "content-too-large": "Choose a smaller file, or split the recording.",
  "unsupported-media-type": "Choose a file of the kind asked for.",
  "results-invalidated": "An input was replaced: process the trial again.",
  "not-processed": "Process the trial first.",
  "invalid-video": "Choose this camera’s own recording — a video in a common format (H.264, VP9, MJPEG…) at the camera’s calibrated image size, with the same frame count and rate as the other cameras — or upload 2D detections instead, then process the trial.",
  "invalid-file": "Choose a file of the kind named above.",
  "missing-inputs": "Upload the 2D detections (.npz) or one video per camera above, then process the trial.",
  "detection-failed": "Replace the videos of the cameras it names and process the trial again; the other cameras' detections are kept and not redone.",
  "no-person-detected": "Check that the subject is in view of that camera (or upload 2D detections instead), then process the trial again.",
  "invalid-detections": "Upload a corrected 2D detections file (its cameras named like the rig's), or the videos instead, then process the trial again.",
  "no-static-pose": "Record a static trial (the subject standing still) in this session and process again, or process without joint angles.",
  "missing-markers": "Process the trial again with anatomical markers (the subject's height and mass entered).",
  "kinematics-failed": "Process the trial again; if it fails again, give the problem type below to the lab's support.",
  "inputs-changed": "An input changed while it ran: process the trial again.",
  "stage-outputs-missing": "Process the trial again.",
  "worker-lost": "Process the trial again.",
  "invalid-calibration": "Ask the lab manager to check the rig's calibration, then process the trial again.",
  "extra-not-installed": "Ask the lab's administrator to install the part named above.",
};

/** "Enter the subject's mass (kg) on the subject's page, then process the trial again." */
function subjectStep(problem: Partial<Problem>): string {
  const names = Array.isArray(problem.missing) ? problem.missing.map(String)
    : typeof problem.field === "string" ? [problem.field] : ["height_m", "mass_kg"];
  const verb = problem.value !== undefined ? "Correct" : "Enter";
  return `${verb} the subject's ${names.map(measurementWords).join(" and ")} on the subject's page, then process the trial again.`;
}

/** The step that fixes the problem, or null where none is known. */
export function nextStep(problem: Partial<Problem>): string | null {
  if (problem.type === "invalid-subject") return subjectStep(problem);
  return STEPS[problem.type ?? ""] ?? null;
}
