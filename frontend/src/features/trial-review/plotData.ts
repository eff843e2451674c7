/**
 * Shaping the trial's results for the review plots: per-marker x/y/z series with their gaps, per-frame
 * ray count and maxRayDistance, box-plot rows and the sortable table of the error report (chart points and
 * gap spans: `components/charts/timeSeries`).
 */
import type { ErrorStats } from "../../api/types";
import type { FrameRange, Series } from "../../components/charts/timeSeries";
import { markerAxis, markerIndex, type MarkerColumns } from "./markerColumns";

export interface MarkerSeries {
  label: string;
  /** (F,) mm, views on the markers document. */
  x: Float32Array;
  y: Float32Array;
  z: Float32Array;
  gaps: FrameRange[];
}

/** x, y, z (mm) of one marker over the frames, and the frames where it is missing. */
export function markerSeries(doc: MarkerColumns, label: string): MarkerSeries {
  const k = markerIndex(doc, label);
  const x = markerAxis(doc, k, 0);
  return { label, x, y: markerAxis(doc, k, 1), z: markerAxis(doc, k, 2), gaps: gapRanges(x) };
}

/** Maximal runs of missing values (null or non-finite), as inclusive frame ranges in time order. */
export function gapRanges(values: Series): FrameRange[] {
  const out: FrameRange[] = [];
  let start = -1;
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    const missing = v === null || !Number.isFinite(v);
    if (missing && start < 0) start = i;
    if (!missing && start >= 0) {
      out.push({ start, end: i - 1 });
      start = -1;
    }
  }
  if (start >= 0) out.push({ start, end: values.length - 1 });
  return out;
}

/**
 * Per frame, over the markers `labels` (all markers when empty): the mean ray count of those reconstructed
 * (NaN when none is) and the largest maxRayDistance (mm, NaN when none has one); (F,) each. Null when the
 * document has no diagnostics.
 */
export function frameQuality(doc: MarkerColumns, labels: string[]): { rayCount: Float32Array; maxRayDistanceMm: Float32Array } | null {
  const { rayCount: rays, maxRayDistanceMm: distances, frameCount: F } = doc;
  if (!rays || !distances) return null;
  const chosen = labels.length > 0 ? labels.map((l) => doc.names.indexOf(l)).filter((k) => k >= 0) : doc.names.map((_, k) => k);
  const rayCount = new Float32Array(F);
  const maxRayDistanceMm = new Float32Array(F).fill(NaN);
  const used = new Uint16Array(F);
  for (const k of chosen) {
    for (let f = 0, i = k * F; f < F; f++, i++) {
      const n = rays[i];
      if (n > 0) {
        rayCount[f] += n;
        used[f] += 1;
      }
      const d = distances[i];
      if (Number.isFinite(d) && !(d <= maxRayDistanceMm[f])) maxRayDistanceMm[f] = d;
    }
  }
  for (let f = 0; f < F; f++) rayCount[f] = used[f] > 0 ? rayCount[f] / used[f] : NaN;
  return { rayCount, maxRayDistanceMm };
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

/** The figures of a marker's errors that its box shows (mm). */
export type BoxStats = Pick<ErrorStats, "count" | "min_mm" | "q1_mm" | "median_mm" | "q3_mm" | "max_mm" | "mean_mm">;

/** Box-plot rows (five-number summaries) of the markers with errors, largest median first. */
export function boxRows(perMarker: Record<string, BoxStats>): BoxRow[] {
  return Object.entries(perMarker)
    .filter(([, s]) => s.count > 0 && [s.min_mm, s.q1_mm, s.median_mm, s.q3_mm, s.max_mm, s.mean_mm].every((v) => v !== null))
    .map(([label, s]) => ({ label, min: s.min_mm!, q1: s.q1_mm!, median: s.median_mm!, q3: s.q3_mm!, max: s.max_mm!,
                            mean: s.mean_mm! }))
    .sort((a, b) => b.median - a.median);
}

/** A column of the per-marker error table. */
export type ErrorColumn = "label" | "mean_mm" | "median_mm" | "std_mm" | "p95_mm" | "max_mm" | "coverage";

/** The figures the table sorts by (mm; coverage a share); null or absent where undefined. */
export type ErrorFigures = Partial<Record<Exclude<ErrorColumn, "label">, number | null>>;

/**
 * Table rows sorted by a column, ascending or descending; missing values (null) always last, ties by label.
 */
export function sortErrorRows<S extends ErrorFigures>(perMarker: Record<string, S>, column: ErrorColumn,
                                                    descending: boolean): { label: string; stats: S }[] {
  const rows = Object.entries(perMarker).map(([label, stats]) => ({ label, stats }));
  const value = (row: { label: string; stats: S }) => (column === "label" ? row.label : row.stats[column] ?? null);
  return rows.sort((a, b) => {
    const [va, vb] = [value(a), value(b)];
    if (va === null || vb === null) return va === vb ? a.label.localeCompare(b.label) : va === null ? 1 : -1;
    const order = typeof va === "string" ? va.localeCompare(vb as string) : (va as number) - (vb as number);
    return (descending ? -order : order) || a.label.localeCompare(b.label);
  });
}
