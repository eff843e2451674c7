/**
 * What the job panel shows while a job runs: the overall time left, and during detection from video each
 * camera's frames done with the worker's estimate of the time left (`detection_progress` of the job).
 */
import type { Job } from "../../api/types";

export type DetectionProgress = NonNullable<Job["detection_progress"]>;

export interface CameraRow {
  camera: string;
  framesDone: number;
  frameCount: number;
  /** Frames done over the camera's frame count, 0..1 (0 before the camera's frame count is known). */
  fraction: number;
  label: string;
}

/**
 * Seconds left, estimated from the progress so far at a steady pace (null until there is enough progress
 * to judge, or once the job ended).
 */
export function secondsLeft(job: Pick<Job, "status" | "progress" | "started_at">, nowMs: number): number | null {
  if (job.status !== "running" || !job.started_at || job.progress < 0.02 || job.progress >= 1) return null;
  const elapsed = (nowMs - Date.parse(job.started_at)) / 1000;
  if (!(elapsed > 0)) return null;
  return (elapsed * (1 - job.progress)) / job.progress;
}

/** "about 5 s left", "about 3 min left" (rounded up; minutes from 90 s on). */
export function formatTimeLeft(seconds: number): string {
  const s = Math.max(0, seconds);
  return s < 90 ? `about ${Math.ceil(s)} s left` : `about ${Math.ceil(s / 60)} min left`;
}

/** The detection's per-camera progress, while the job runs its detect stage (null otherwise). */
export function runningDetection(job: Pick<Job, "status" | "stage" | "detection_progress">): DetectionProgress | null {
  return job.status === "running" && job.stage === "detect" ? job.detection_progress ?? null : null;
}

/** One row per camera: frames done of its frame count. */
export function cameraRows(detection: DetectionProgress): CameraRow[] {
  return detection.cameras.map(({ camera, frames_done, frame_count }) => ({
    camera,
    framesDone: frames_done,
    frameCount: frame_count,
    fraction: frame_count > 0 ? Math.min(1, frames_done / frame_count) : 0,
    label: frame_count > 0 ? `${frames_done} / ${frame_count} frames` : "waiting",
  }));
}

/**
 * The detection's time left now: the worker's estimate when it wrote it (the job's heartbeat) less the time
 * since; null while the worker has no estimate.
 */
export function detectionSecondsLeft(detection: DetectionProgress, heartbeatAt: string | null, nowMs: number): number | null {
  if (detection.seconds_left === null) return null;
  const since = heartbeatAt ? Math.max(0, (nowMs - Date.parse(heartbeatAt)) / 1000) : 0;
  return Math.max(0, detection.seconds_left - since);
}
