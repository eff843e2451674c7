/**
 * Uploads from the browser: checks before sending (a trial's detections and videos, a rig's calibration and
 * wand recording), the 2D detections (one PUT with progress) and camera videos through the API's resumable
 * protocol (open → PATCH chunks with Content-Range → complete), which resumes from the committed offset after
 * a network drop or a page reload.
 */
import { sha256 } from "@noble/hashes/sha2.js";
import { bytesToHex } from "@noble/hashes/utils.js";
import { API_BASE, authHeaders, problemOf, request } from "./client";
import { ApiError, asProblem } from "./problem";

export const VIDEO_EXTENSIONS = [".mp4", ".mov", ".avi", ".mkv", ".webm"];
/** The service's default limits (the service checks again and answers 413 past its own). */
export const LIMITS = { detections: 1 << 30, video: 50 * 2 ** 30, calibration: 1 << 20, wand: 256 << 20 };
export const CHUNK_BYTES = 2 << 20;
const RETRY_DELAYS_MS = [500, 1000, 2000, 4000, 8000];

/** Calibration files the service imports (the name picks the format). */
export const CALIBRATION_EXTENSIONS = [".toml", ".qca.txt", ".qca"];

export type UploadKind = "detections" | "video" | "calibration" | "wand";

export interface FileLike {
  name: string;
  size: number;
  type: string;
}

/** Why the file cannot be sent as `kind`, or null when it can. */
export function checkFile(kind: UploadKind, file: FileLike, limits = LIMITS): string | null {
  const name = file.name.toLowerCase();
  if (file.size === 0) return `${file.name} is empty`;
  if (kind === "detections") {
    if (!name.endsWith(".npz")) return `${file.name} is not 2D detections: choose the .npz file (keypoints, camera_names, keypoint_names, frame_rate)`;
  } else if (kind === "calibration") {
    if (!CALIBRATION_EXTENSIONS.some((ext) => name.endsWith(ext))) {
      return `${file.name} is not a calibration: choose a Pose2Sim/anipose .toml or a Qualisys .qca.txt file`;
    }
  } else if (kind === "wand") {
    if (!name.endsWith(".npz")) return `${file.name} is not a wand recording: choose the .npz of wand marker centroids`;
  } else if (!file.type.startsWith("video/") && !VIDEO_EXTENSIONS.some((ext) => name.endsWith(ext))) {
    return `${file.name} is not a video (${VIDEO_EXTENSIONS.join(", ")})`;
  }
  if (file.size > limits[kind]) return `${file.name} is ${formatBytes(file.size)}; the service takes at most ${formatBytes(limits[kind])}`;
  return null;
}

export function formatBytes(n: number): string {
  const units = ["B", "KiB", "MiB", "GiB", "TiB"];
  let value = n;
  let unit = 0;
  while (value >= 1024 && unit < units.length - 1) {
    value /= 1024;
    unit += 1;
  }
  return `${unit === 0 ? value : value.toFixed(1)} ${units[unit]}`;
}

/** The chunks [start, end) of a file of `size` bytes from `offset` on. */
export function chunkRanges(size: number, offset: number, chunk = CHUNK_BYTES): [number, number][] {
  const out: [number, number][] = [];
  for (let start = offset; start < size; start += chunk) out.push([start, Math.min(start + chunk, size)]);
  return out;
}

/**
 * One request sent with XMLHttpRequest, for its upload progress (`onBytes(sent)` as the body goes out).
 * Resolves with the response headers of a 2xx answer; rejects with the API's problem, or a plain Error when
 * the connection drops (a `network-error` problem).
 */
export function sendWithProgress(method: string, path: string, headers: Record<string, string>, body: Blob,
                                 onBytes: (sent: number) => void): Promise<{ header: (name: string) => string | null }> {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open(method, `${API_BASE}${path}`);
    xhr.withCredentials = true;
    for (const [name, value] of Object.entries({ ...headers, ...authHeaders(method) })) xhr.setRequestHeader(name, value);
    xhr.upload.onprogress = (e) => onBytes(e.loaded);
    xhr.onload = async () => {
      if (xhr.status >= 200 && xhr.status < 300) {
        onBytes(body.size);
        resolve({ header: (name) => xhr.getResponseHeader(name) });
        return;
      }
      const response = new Response(xhr.responseText, { status: xhr.status, statusText: xhr.statusText,
                                                         headers: { "Content-Type": xhr.getResponseHeader("Content-Type") ?? "application/json" } });
      reject(new ApiError(await problemOf(response)));
    };
    xhr.onerror = () => reject(new Error("the connection dropped while sending the file"));
    xhr.send(body);
  });
}

/** PUT the detections with upload progress (0..1); rejects with the API's problem. */
export async function putDetections(trialId: number, file: File, onProgress: (fraction: number) => void): Promise<void> {
  await sendWithProgress("PUT", `/trials/${trialId}/detections`, { "Content-Type": "application/octet-stream" }, file,
                         (sent) => onProgress(file.size > 0 ? sent / file.size : 1));
}

/** SHA-256 (hex) of a file, read a slice at a time (the service checks it when the upload completes). */
export async function fileSha256(file: Blob, slice = 8 << 20): Promise<string> {
  const hash = sha256.create();
  for (let start = 0; start < file.size; start += slice) {
    hash.update(new Uint8Array(await file.slice(start, start + slice).arrayBuffer()));
  }
  return bytesToHex(hash.digest());
}

const resumeKey = (trialId: number, camera: string, file: File) =>
  `anatomocap.upload.${trialId}.${camera}.${file.name}.${file.size}.${file.lastModified}`;

async function committedOffset(path: string): Promise<number> {
  const response = await request(path, { method: "HEAD" });
  return Number(response.headers.get("Upload-Offset") ?? "0");
}

const sleep = (ms: number) => new Promise((resolve) => setTimeout(resolve, ms));

export interface VideoProgress {
  fraction: number;
  /** Bytes the service has (committed) plus those of the chunk on its way. */
  sentBytes: number;
  /** Set while waiting to retry after a failed chunk. */
  retrying: string | null;
}

/**
 * Send one camera's video resumably. A failed chunk (network drop, 5xx) is retried from the offset the
 * service says it has, with growing waits; an upload left open by an earlier page resumes where it was.
 */
export async function uploadVideo(trialId: number, camera: string, file: File,
                                  onProgress: (p: VideoProgress) => void): Promise<void> {
  const base = `/trials/${trialId}/videos/${encodeURIComponent(camera)}/uploads`;
  const key = resumeKey(trialId, camera, file);
  let uploadId = localStorage.getItem(key);
  let offset = 0;
  if (uploadId) {
    try {
      offset = await committedOffset(`${base}/${uploadId}`);
    } catch {
      uploadId = null;
    }
  }
  if (!uploadId) {
    const opened = await request(base, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ size_bytes: file.size, content_type: file.type.startsWith("video/") ? file.type : "application/octet-stream" }),
    });
    uploadId = ((await opened.json()) as { id: string }).id;
    localStorage.setItem(key, uploadId);
  }
  const path = `${base}/${uploadId}`;
  let failures = 0;
  while (offset < file.size) {
    const [start, end] = chunkRanges(file.size, offset)[0];
    try {
      const response = await sendWithProgress("PATCH", path,
        { "Content-Type": "application/octet-stream", "Content-Range": `bytes ${start}-${end - 1}/${file.size}` },
        file.slice(start, end), (sent) => onProgress({ fraction: (start + sent) / file.size, sentBytes: start + sent, retrying: null }));
      offset = Number(response.header("Upload-Offset") ?? end);
      failures = 0;
      onProgress({ fraction: offset / file.size, sentBytes: offset, retrying: null });
    } catch (error) {
      const problem = asProblem(error);
      const transient = problem.status === 0 || problem.status >= 500 || problem.type === "offset-mismatch" || problem.type === "upload-busy";
      if (!transient || failures >= RETRY_DELAYS_MS.length) throw error;
      onProgress({ fraction: offset / file.size, sentBytes: offset, retrying: `${problem.detail}; resuming…` });
      await sleep(RETRY_DELAYS_MS[failures]);
      failures += 1;
      try {
        offset = await committedOffset(path);
      } catch {
        // still offline: the next attempt finds out again
      }
    }
  }
  onProgress({ fraction: 1, sentBytes: file.size, retrying: "checking the file…" });
  const checksum = await fileSha256(file);
  await request(`${path}/complete`, { method: "POST", headers: { "Content-Type": "application/json" },
                                      body: JSON.stringify({ sha256: checksum }) });
  localStorage.removeItem(key);
  onProgress({ fraction: 1, sentBytes: file.size, retrying: null });
}
