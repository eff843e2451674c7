/**
 * The review page's state in its URL, so that a link shows the same trial, frame, camera and markers:
 * `/trials/12/review?frame=40&camera=cam03&markers=RASIS,LASIS&speed=0.5`.
 */

export interface ReviewState {
  /** 0-based frame index. */
  frame: number;
  /** Camera shown with the overlay, or null for the first camera of the calibration. */
  camera: string | null;
  /** Selected marker labels, in the order chosen. */
  markers: string[];
  /** Playback speed, a multiple of real time. */
  speed: number;
}

export const SPEEDS = [0.1, 0.25, 0.5, 1, 2] as const;
const LABEL = /^[A-Za-z0-9_.-]{1,64}$/;

/** The state a query string names; anything malformed falls back to the default (frame 0, speed 1, …). */
export function parseReviewState(search: string | URLSearchParams, frameCount?: number): ReviewState {
  const params = typeof search === "string" ? new URLSearchParams(search) : search;
  const rawFrame = Number.parseInt(params.get("frame") ?? "", 10);
  let frame = Number.isFinite(rawFrame) && rawFrame >= 0 ? rawFrame : 0;
  if (frameCount !== undefined) frame = Math.min(frame, Math.max(frameCount - 1, 0));
  const camera = params.get("camera");
  const markers = (params.get("markers") ?? "")
    .split(",")
    .filter((label, i, all) => LABEL.test(label) && all.indexOf(label) === i);
  const rawSpeed = Number(params.get("speed"));
  const speed = (SPEEDS as readonly number[]).includes(rawSpeed) ? rawSpeed : 1;
  return { frame, camera: camera && LABEL.test(camera) ? camera : null, markers, speed };
}

/** The query string of a state (defaults left out), in a fixed order. */
export function formatReviewState(state: ReviewState): string {
  const params = new URLSearchParams();
  if (state.frame > 0) params.set("frame", String(Math.trunc(state.frame)));
  if (state.camera) params.set("camera", state.camera);
  if (state.markers.length > 0) params.set("markers", state.markers.join(","));
  if (state.speed !== 1) params.set("speed", String(state.speed));
  return params.toString();
}

/** The state with `label` added to or removed from the selection. */
export function toggleMarker(state: ReviewState, label: string): ReviewState {
  const markers = state.markers.includes(label)
    ? state.markers.filter((m) => m !== label)
    : [...state.markers, label];
  return { ...state, markers };
}
