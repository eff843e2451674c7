/**
 * The review page's state in its URL, so that a link shows the same trial, frame, camera and markers:
 * `/trials/12/review?frame=40&camera=cam03&markers=RASIS,LASIS&speed=0.5`. Every part is validated against
 * the trial; a part that does not fit is dropped and named in a note, so a bad link never blanks the page.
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

/** What the trial offers, to check a link against. */
export interface ReviewLimits {
  frameCount: number;
  markerNames: readonly string[];
  cameraNames: readonly string[];
}

/** How long the address waits for the frame to settle before it is rewritten (a step or playback). */
export const URL_DELAY_MS = 300;

export const SPEEDS = [0.1, 0.25, 0.5, 1, 2] as const;
const LABEL = /^[A-Za-z0-9_.-]{1,64}$/;

const shown = (text: string) => JSON.stringify(text.length > 40 ? `${text.slice(0, 40)}…` : text);

/**
 * The state a query string names, checked against the trial when `limits` are given, and a note for each
 * part dropped (a malformed or out-of-range frame, an unknown camera or marker, a speed not offered).
 */
export function validateReviewState(search: string | URLSearchParams, limits?: ReviewLimits): { state: ReviewState; notes: string[] } {
  const params = typeof search === "string" ? new URLSearchParams(search) : search;
  const notes: string[] = [];
  const state: ReviewState = { frame: 0, camera: null, markers: [], speed: 1 };
  const rawFrame = params.get("frame");
  if (rawFrame !== null) {
    const frame = /^\d{1,9}$/.test(rawFrame) ? Number(rawFrame) : NaN;
    if (!Number.isFinite(frame)) {
      notes.push(`frame ${shown(rawFrame)} is not a frame number: showing frame 0`);
    } else if (limits && frame > limits.frameCount - 1) {
      state.frame = Math.max(limits.frameCount - 1, 0);
      notes.push(`frame ${frame} is past the trial's last frame (${state.frame}): showing the last frame`);
    } else {
      state.frame = frame;
    }
  }
  const camera = params.get("camera");
  if (camera !== null) {
    if (!LABEL.test(camera) || (limits && !limits.cameraNames.includes(camera))) {
      notes.push(`camera ${shown(camera)} is not a camera of this trial${limits ? ` (it has ${limits.cameraNames.join(", ")})` : ""}`);
    } else {
      state.camera = camera;
    }
  }
  const rawMarkers = params.get("markers");
  if (rawMarkers !== null) {
    const unknown: string[] = [];
    for (const label of rawMarkers.split(",").filter((l) => l !== "")) {
      if (!LABEL.test(label) || (limits && !limits.markerNames.includes(label))) unknown.push(label);
      else if (!state.markers.includes(label)) state.markers.push(label);
    }
    if (unknown.length > 0) {
      notes.push(`${unknown.length === 1 ? "marker" : "markers"} ${unknown.map(shown).join(", ")} ${unknown.length === 1 ? "is" : "are"} not in this trial: left out of the selection`);
    }
  }
  const rawSpeed = params.get("speed");
  if (rawSpeed !== null) {
    const speed = Number(rawSpeed);
    if ((SPEEDS as readonly number[]).includes(speed)) state.speed = speed;
    else notes.push(`speed ${shown(rawSpeed)} is not offered (${SPEEDS.join(", ")}): playing at 1×`);
  }
  return { state, notes };
}

/** The state a query string names (see `validateReviewState`), without the notes. */
export function parseReviewState(search: string | URLSearchParams, limits?: ReviewLimits): ReviewState {
  return validateReviewState(search, limits).state;
}

/** The query string of a state (defaults left out), in a fixed order. */
export function formatReviewState(state: ReviewState): string {
  const params = new URLSearchParams();
  if (state.frame !== 0) params.set("frame", String(state.frame));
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
