/**
 * Time series for the charts: values over a trial's frames, ranges of frames, the chart points of a series,
 * gap spans in seconds and the frame nearest a time (what `TimePlot` draws and seeks with).
 */

/** Values over the frames; null or NaN where missing. */
export type Series = ArrayLike<number | null>;

/** Inclusive range of frame indices. */
export interface FrameRange {
  start: number;
  end: number;
}

/** Chart points of a series: [t0, v0, t1, v1, …] (s, value), NaN where missing (the line is broken there). */
export function timePoints(time_s: ArrayLike<number>, values: Series): Float64Array {
  const out = new Float64Array(2 * values.length);
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    out[2 * i] = time_s[i];
    out[2 * i + 1] = v === null || !Number.isFinite(v) ? NaN : v;
  }
  return out;
}

/** Gap ranges as time spans (s) from the start of the first missing frame to the end of the last, for shading. */
export function gapSpans(gaps: FrameRange[], time_s: ArrayLike<number>, frameRate: number): [number, number][] {
  const half = 0.5 / frameRate;
  return gaps.map((g) => [(time_s[g.start] ?? g.start / frameRate) - half, (time_s[g.end] ?? g.end / frameRate) + half]);
}

/** The frame whose time is nearest `t` (s), within the trial. */
export function frameAt(time_s: ArrayLike<number>, t: number): number {
  let lo = 0;
  let hi = time_s.length - 1;
  if (hi < 0) return 0;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (time_s[mid] <= t) lo = mid; else hi = mid;
  }
  return Math.abs(time_s[hi] - t) < Math.abs(time_s[lo] - t) ? hi : lo;
}
