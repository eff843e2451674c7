/**
 * Curves over the normalised gait cycle (0–100 %, one sample a percent) as chart series: a mean with a ±1 SD
 * band, drawn by the kinematics page (one trial) and the session report (a session, another visit, the lab's
 * reference band). Angles in degrees.
 */
import type { EChartsCoreOption } from "echarts/core";

/** A mean curve and its SD over the gait cycle, degrees, one value a sample (101 samples: 0, 1, …, 100 %). */
export interface BandCurve {
  mean_deg: (number | null)[];
  sd_deg: (number | null)[];
}

type Point = [number, number | null];

/** Percent of the gait cycle at each of the curves' samples (101 samples: 0, 1, …, 100). */
export function cyclePercent(samples: number): number[] {
  return Array.from({ length: samples }, (_, i) => (samples > 1 ? (100 * i) / (samples - 1) : 0));
}

const finite = (v: number | null | undefined): v is number => typeof v === "number" && Number.isFinite(v);

/**
 * A curve as chart series: [percent, mean], and the ±1 SD band as a lower edge and a band height
 * (stacked: lower + height = upper). Samples that are not finite are null (a gap).
 */
export function cycleBand(curve: BandCurve): { mean: Point[]; lower: Point[]; height: Point[] } {
  const x = cyclePercent(curve.mean_deg.length);
  const mean = (i: number) => curve.mean_deg[i];
  const sd = (i: number) => curve.sd_deg[i];
  return {
    mean: x.map((p, i) => [p, finite(mean(i)) ? mean(i) : null]),
    lower: x.map((p, i) => [p, finite(mean(i)) && finite(sd(i)) ? (mean(i) as number) - (sd(i) as number) : null]),
    height: x.map((p, i) => [p, finite(mean(i)) && finite(sd(i)) ? 2 * (sd(i) as number) : null]),
  };
}

export interface BandStyle {
  color: string;
  /** Opacity of the shaded ±1 SD band (0.18 unless given). */
  opacity?: number;
  /** The mean's line: solid 2 px unless given. */
  meanLine?: { width?: number; type?: "solid" | "dashed" | "dotted" };
}

/**
 * ECharts series of one curve named `label`: its −1 SD edge (invisible), the 2 SD band stacked on it (shaded)
 * and the mean. The stack adds whatever the signs (`stackStrategy: "all"`): ECharts' default ("samesign")
 * draws a band whose lower edge is negative from zero instead. The band's series names end in "SD", so that a
 * legend can leave them out (`legendNames`).
 */
export function bandSeries(label: string, curve: BandCurve, style: BandStyle): object[] {
  const band = cycleBand(curve);
  const stacked = { stack: `sd-${label}`, stackStrategy: "all", symbol: "none", lineStyle: { opacity: 0 }, tooltip: { show: false }, silent: true };
  return [
    { name: `${label} −1 SD`, type: "line", data: band.lower, ...stacked },
    { name: `${label} ±1 SD`, type: "line", data: band.height, ...stacked, areaStyle: { color: style.color, opacity: style.opacity ?? 0.18 } },
    meanSeries(label, curve, style),
  ];
}

/** The mean of a curve alone, as one ECharts line named `label` (an overlaid visit, a ground truth). */
export function meanSeries(label: string, curve: BandCurve, style: BandStyle): object {
  return { name: label, type: "line", data: cycleBand(curve).mean, symbol: "none", color: style.color,
           lineStyle: { width: style.meanLine?.width ?? 2, type: style.meanLine?.type ?? "solid" } };
}

/** The series' names a legend shows: the means, not the band edges. */
export function legendNames(series: object[]): string[] {
  return series.map((s) => (s as { name: string }).name).filter((n) => !n.endsWith(" SD"));
}

/**
 * The chart of curves over the gait cycle (0–100 % on x, degrees on y): the legend of the means under it, the
 * value under the pointer, zoom with the wheel. `grid` moves the plot's top and bottom edges (px).
 */
export function cycleChartOption(series: object[], grid: { top: number; bottom: number }): EChartsCoreOption {
  return {
    animation: false,
    legend: { bottom: 0, textStyle: { fontSize: 11 }, data: legendNames(series) },
    grid: { left: 56, right: 16, ...grid },
    tooltip: { trigger: "axis", valueFormatter: (v: unknown) => (typeof v === "number" ? `${v.toFixed(1)}°` : "—") },
    xAxis: { type: "value", min: 0, max: 100, name: "gait cycle (%)", nameLocation: "middle", nameGap: 24 },
    yAxis: { type: "value", name: "angle (°)", nameLocation: "middle", nameGap: 38, scale: true },
    dataZoom: [{ type: "inside", xAxisIndex: 0, filterMode: "none" }],
    series,
  };
}
