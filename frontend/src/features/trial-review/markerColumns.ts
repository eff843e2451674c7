/**
 * The review's markers in the API's compact binary form (`GET /trials/{id}/markers?format=f32`, the
 * `anatomocap-markers-f32` document of backend/anatomocap/io/markers_f32.py): typed-array views on the fetched
 * bytes, so that a 10-minute trial is read without parsing a number. F frames, K markers; positions in mm,
 * marker-major (K, 3, F) so that one marker's x, y or z over the trial is one contiguous run; NaN where missing.
 */

export interface MarkerColumns {
  names: string[];
  frameRate: number;
  frameCount: number;
  metadata: Record<string, unknown>;
  /** (F,) s. */
  time_s: Float64Array;
  /** (K, 3, F) mm, NaN where missing. */
  positions_mm: Float32Array;
  /** (K, F) rays used per estimate, or null when the document has none. */
  rayCount: Uint8Array | null;
  /** (K, F) mm, NaN where there is no estimate, or null when the document has none. */
  maxRayDistanceMm: Float32Array | null;
}

interface ArraySpec {
  dtype: "float64" | "float32" | "uint8";
  shape: number[];
  offset: number;
}

const MAGIC = "AMF1";
const VIEWS = { float64: Float64Array, float32: Float32Array, uint8: Uint8Array } as const;

/** The document's arrays as views on `buffer` (no copy); throws on another format or a truncated document. */
export function decodeMarkers(buffer: ArrayBuffer): MarkerColumns {
  const bytes = new Uint8Array(buffer);
  if (bytes.length < 8 || String.fromCharCode(...bytes.subarray(0, 4)) !== MAGIC) {
    throw new Error("the markers are not an anatomocap-markers-f32 document");
  }
  const headerLength = new DataView(buffer).getUint32(4, true);
  const header = JSON.parse(new TextDecoder().decode(bytes.subarray(8, 8 + headerLength)));
  if (header.format !== "anatomocap-markers-f32" || header.version !== 1) {
    throw new Error(`markers of format ${header.format} version ${header.version}, expected anatomocap-markers-f32 version 1`);
  }
  const base = 8 + headerLength;
  const view = <K extends keyof typeof VIEWS>(name: string, dtype: K): InstanceType<(typeof VIEWS)[K]> | null => {
    const spec = header.arrays[name] as ArraySpec | undefined;
    if (!spec) return null;
    if (spec.dtype !== dtype) throw new Error(`array ${name} is ${spec.dtype}, expected ${dtype}`);
    const length = spec.shape.reduce((a, b) => a * b, 1);
    const Kind = VIEWS[dtype];
    if (base + spec.offset + length * Kind.BYTES_PER_ELEMENT > buffer.byteLength) throw new Error(`array ${name} is cut short`);
    return new Kind(buffer, base + spec.offset, length) as InstanceType<(typeof VIEWS)[K]>;
  };
  const time_s = view("time_s", "float64");
  const positions_mm = view("positions_mm", "float32");
  if (!time_s || !positions_mm) throw new Error("the markers document lacks time_s or positions_mm");
  return { names: header.names, frameRate: header.frame_rate, frameCount: header.n_frames, metadata: header.metadata ?? {},
           time_s, positions_mm, rayCount: view("ray_count", "uint8"), maxRayDistanceMm: view("max_ray_distance_mm", "float32") };
}

/** Index of marker `label`; throws naming the trial's markers when it has no such marker. */
export function markerIndex(doc: MarkerColumns, label: string): number {
  const k = doc.names.indexOf(label);
  if (k < 0) throw new Error(`no marker ${label} in this trial (it has ${doc.names.join(", ")})`);
  return k;
}

/** Axis `axis` (0 x, 1 y, 2 z) of marker k over the trial, mm: a view, (F,). */
export function markerAxis(doc: MarkerColumns, k: number, axis: 0 | 1 | 2): Float32Array {
  const start = (k * 3 + axis) * doc.frameCount;
  return doc.positions_mm.subarray(start, start + doc.frameCount);
}

/** Every marker's [x, y, z] (mm) at one frame, null where a coordinate is missing: (K,). */
export function framePositions(doc: MarkerColumns, frame: number): ([number, number, number] | null)[] {
  const F = doc.frameCount;
  const p = doc.positions_mm;
  return doc.names.map((_, k) => {
    const x = p[k * 3 * F + frame];
    const y = p[(k * 3 + 1) * F + frame];
    const z = p[(k * 3 + 2) * F + frame];
    return Number.isFinite(x) && Number.isFinite(y) && Number.isFinite(z) ? [x, y, z] : null;
  });
}
