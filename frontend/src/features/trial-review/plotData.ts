/**
 * Shaping the trial's results for the review plots: per-marker x/y/z series with their gaps, per-frame
 * ray count and maxRayDistance, chart points and gap spans, box-plot rows and the sortable table of the error
 * report.
 */

/** The API's markers JSON (`anatomocap-markers` version 1); positions mm, null where missing. */
export interface MarkersDocument {
  names: string[];
  frame_rate: number;
  time_s: number[];
  positions_mm: ((number | null)[] | null)[][];
  ray_count?: number[][];
  max_ray_distance_mm?: (number | null)[][];
  metadata?: Record<string, unknown>;
}

export type Series = (number | null)[];

export interface MarkerSeries {
  label: string;
  x: Series;
  y: Series;
  z: Series;
  gaps: FrameRange[];
}

/** Inclusive range of frame indices. */
export interface FrameRange {
  start: number;
  end: number;
}

/** x, y, z (mm) of one marker over the frames, and the frames where it is missing. */
export function markerSeries(doc: MarkersDocument, label: string): MarkerSeries {
  const k = doc.names.indexOf(label);
  if (k < 0) throw new Error(`no marker ${label} in this trial (it has ${doc.names.join(", ")})`);
  const axis = (i: number): Series => doc.positions_mm.map((frame) => frame[k]?.[i] ?? null);
  const x = axis(0);
  return { label, x, y: axis(1), z: axis(2), gaps: gapRanges(x) };
}

/** Maximal runs of missing values (null or non-finite), as inclusive frame ranges in time order. */
export function gapRanges(values: Series): FrameRange[] {
  const out: FrameRange[] = [];
  let start = -1;
  values.forEach((v, i) => {
    const missing = v === null || !Number.isFinite(v);
    if (missing && start < 0) start = i;
    if (!missing && start >= 0) {
      out.push({ start, end: i - 1 });
      start = -1;
    }
  });
  if (start >= 0) out.push({ start, end: values.length - 1 });
  return out;
}

/**
 * Per frame, over the markers `labels` (all markers when empty): the mean ray count of those reconstructed
 * (null when none is) and the largest maxRayDistance (mm, null when none has one). Null series when the
 * document has no diagnostics.
 */
export function frameQuality(doc: MarkersDocument, labels: string[]): { rayCount: Series; maxRayDistanceMm: Series } | null {
  if (!doc.ray_count || !doc.max_ray_distance_mm) return null;
  const chosen = labels.length > 0 ? labels.map((l) => doc.names.indexOf(l)).filter((k) => k >= 0)
    : doc.names.map((_, k) => k);
  const rayCount = doc.ray_count.map((row) => {
    const used = chosen.map((k) => row[k]).filter((n) => n > 0);
    return used.length > 0 ? used.reduce((a, b) => a + b, 0) / used.length : null;
  });
  const maxRayDistanceMm = doc.max_ray_distance_mm.map((row) => {
    const present = chosen.map((k) => row[k]).filter((d): d is number => d !== null && Number.isFinite(d));
    return present.length > 0 ? Math.max(...present) : null;
  });
  return { rayCount, maxRayDistanceMm };
}

/** [time_s, value] pairs of a series for a chart (null values stay null: the line is broken there). */
export function timePoints(time_s: readonly number[], values: Series): [number, number | null][] {
  return values.map((v, i) => [time_s[i], v === null || !Number.isFinite(v) ? null : v]);
}

/** Gap ranges as time spans (s) from the start of the first missing frame to the end of the last, for shading. */
export function gapSpans(gaps: FrameRange[], time_s: readonly number[], frameRate: number): [number, number][] {
  const half = 0.5 / frameRate;
  return gaps.map((g) => [(time_s[g.start] ?? g.start / frameRate) - half, (time_s[g.end] ?? g.end / frameRate) + half]);
}

/** The frame whose time is nearest `t` (s), within the trial. */
export function frameAt(time_s: readonly number[], t: number): number {
  let lo = 0;
  let hi = time_s.length - 1;
  if (hi < 0) return 0;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (time_s[mid] <= t) lo = mid; else hi = mid;
  }
  return Math.abs(time_s[hi] - t) < Math.abs(time_s[lo] - t) ? hi : lo;
}

/** Error statistics of one marker in the report (mm). */
export interface MarkerErrorStats {
  count: number;
  mean_mm: number | null;
  median_mm: number | null;
  min_mm: number | null;
  q1_mm: number | null;
  q3_mm: number | null;
  max_mm: number | null;
  p95_mm?: number | null;
  std_mm?: number | null;
  coverage?: number | null;
}

export interface BoxRow {
  label: string;
  min: number;
  q1: number;
  median: number;
  q3: number;
  max: number;
  mean: number;
}

/** Box-plot rows (five-number summaries) of the markers with errors, largest median first. */
export function boxRows(perMarker: Record<string, MarkerErrorStats>): BoxRow[] {
  return Object.entries(perMarker)
    .filter(([, s]) => s.count > 0 && [s.min_mm, s.q1_mm, s.median_mm, s.q3_mm, s.max_mm, s.mean_mm].every((v) => v !== null))
    .map(([label, s]) => ({ label, min: s.min_mm!, q1: s.q1_mm!, median: s.median_mm!, q3: s.q3_mm!, max: s.max_mm!,
                            mean: s.mean_mm! }))
    .sort((a, b) => b.median - a.median);
}

/** A column of the per-marker error table. */
export type ErrorColumn = "label" | "mean_mm" | "median_mm" | "std_mm" | "p95_mm" | "max_mm" | "coverage";

/**
 * Table rows sorted by a column, ascending or descending; missing values (null) always last, ties by label.
 */
export function sortErrorRows(perMarker: Record<string, MarkerErrorStats>, column: ErrorColumn,
                              descending: boolean): { label: string; stats: MarkerErrorStats }[] {
  const rows = Object.entries(perMarker).map(([label, stats]) => ({ label, stats }));
  const value = (row: { label: string; stats: MarkerErrorStats }) => (column === "label" ? row.label : row.stats[column] ?? null);
  return rows.sort((a, b) => {
    const [va, vb] = [value(a), value(b)];
    if (va === null || vb === null) return va === vb ? a.label.localeCompare(b.label) : va === null ? 1 : -1;
    const order = typeof va === "string" ? va.localeCompare(vb as string) : (va as number) - (vb as number);
    return (descending ? -order : order) || a.label.localeCompare(b.label);
  });
}
