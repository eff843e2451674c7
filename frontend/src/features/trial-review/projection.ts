/**
 * Projection of 3D virtual markers into a camera's image, as OpenCV's `projectPoints` does (pinhole with
 * radial-tangential distortion k1 k2 p1 p2 [k3 [k4 k5 k6]], or the fisheye model k1..k4), so that the
 * markers drawn on a video frame sit where the triangulation put them (ALGORITHMS.md §1).
 */

export interface CameraModel {
  name: string;
  /** Image [width, height], pixels. */
  size_px: number[];
  /** 3×3 intrinsic matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], pixels. */
  matrix: number[][];
  distortion: number[];
  /** Rodrigues vector of cam_from_world (x_cam = R x_world + t). */
  rotation: number[];
  /** t of cam_from_world, metres. */
  translation_m: number[];
  fisheye: boolean;
}

type Vec3 = [number, number, number];
type Mat3 = [Vec3, Vec3, Vec3];

/** The rotation matrix of a Rodrigues vector (axis × angle, radians). */
export function rodrigues(r: number[]): Mat3 {
  const theta = Math.hypot(r[0], r[1], r[2]);
  if (theta < 1e-12) return [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  const [x, y, z] = [r[0] / theta, r[1] / theta, r[2] / theta];
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const v = 1 - c;
  return [
    [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
    [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
    [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
  ];
}

/**
 * Pixel position of a world point in millimetres, or null when it is missing or behind the camera
 * (z_cam ≤ 0).
 */
export function projectPoint(camera: CameraModel, pointMm: readonly (number | null)[] | null): [number, number] | null {
  if (!pointMm || pointMm.some((v) => v === null || !Number.isFinite(v))) return null;
  const p = (pointMm as number[]).map((v) => v / 1000);
  const R = rodrigues(camera.rotation);
  const t = camera.translation_m;
  const xc = R[0][0] * p[0] + R[0][1] * p[1] + R[0][2] * p[2] + t[0];
  const yc = R[1][0] * p[0] + R[1][1] * p[1] + R[1][2] * p[2] + t[1];
  const zc = R[2][0] * p[0] + R[2][1] * p[1] + R[2][2] * p[2] + t[2];
  if (!(zc > 1e-9)) return null;
  const [x, y] = [xc / zc, yc / zc];
  const [xd, yd] = camera.fisheye ? fisheyeDistort(x, y, camera.distortion) : distort(x, y, camera.distortion);
  const K = camera.matrix;
  return [K[0][0] * xd + K[0][1] * yd + K[0][2], K[1][1] * yd + K[1][2]];
}

function distort(x: number, y: number, d: number[]): [number, number] {
  const [k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0] = d;
  const r2 = x * x + y * y;
  const radial = (1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2) / (1 + k4 * r2 + k5 * r2 * r2 + k6 * r2 * r2 * r2);
  return [
    x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
    y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y,
  ];
}

function fisheyeDistort(x: number, y: number, d: number[]): [number, number] {
  const [k1 = 0, k2 = 0, k3 = 0, k4 = 0] = d;
  const r = Math.hypot(x, y);
  if (r < 1e-12) return [x, y];
  const theta = Math.atan(r);
  const t2 = theta * theta;
  const thetaD = theta * (1 + k1 * t2 + k2 * t2 * t2 + k3 * t2 * t2 * t2 + k4 * t2 * t2 * t2 * t2);
  return [(thetaD / r) * x, (thetaD / r) * y];
}

/** Projected markers of one frame: label and pixel position of each marker the camera sees. */
export function projectFrame(camera: CameraModel, names: string[], framePositionsMm: ((number | null)[] | null)[]):
    { label: string; x: number; y: number }[] {
  const out: { label: string; x: number; y: number }[] = [];
  names.forEach((label, k) => {
    const px = projectPoint(camera, framePositionsMm[k] ?? null);
    if (px) out.push({ label, x: px[0], y: px[1] });
  });
  return out;
}
