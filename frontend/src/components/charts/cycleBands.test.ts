import { init } from "echarts";
import { describe, expect, it } from "vitest";
import { bandSeries, cycleBand, cyclePercent, legendNames, meanSeries } from "./cycleBands";

/** A knee-like curve: 101 samples, a mean rising 0 → 60° and an SD of 3° throughout. */
const curve = { mean_deg: Array.from({ length: 101 }, (_, i) => 0.6 * i), sd_deg: Array(101).fill(3) };

describe("gait cycle bands", () => {
  it("spans 0–100 % in 101 samples", () => {
    const x = cyclePercent(101);
    expect([x[0], x[50], x[100]]).toEqual([0, 50, 100]);
  });

  it("stacks a ±1 SD band under the mean: lower = mean − sd, lower + height = mean + sd", () => {
    const band = cycleBand(curve);
    expect(band.mean).toHaveLength(101);
    for (const i of [0, 25, 60, 100]) {
      const [, mean] = band.mean[i];
      expect(mean).toBeCloseTo(0.6 * i, 9);
      expect(band.lower[i][1]).toBeCloseTo(mean! - 3, 9);
      expect(band.lower[i][1]! + band.height[i][1]!).toBeCloseTo(mean! + 3, 9);
      expect(band.mean[i][0]).toBe(i);
    }
  });

  it("leaves gaps where a sample is missing", () => {
    const band = cycleBand({ mean_deg: [1, Number.NaN, 3, null], sd_deg: [1, 1, Number.NaN, 1] });
    expect(band.mean.map(([, v]) => v)).toEqual([1, null, 3, null]);
    expect(band.height.map(([, v]) => v)).toEqual([2, null, null, null]);
  });

  it("names the band's edges so that a legend shows the means only", () => {
    const series = [...bandSeries("right (3 cycles)", curve, { color: "#1f77b4" }), meanSeries("earlier visit, right", curve, { color: "#1f77b4", meanLine: { type: "dashed" } })];
    expect(legendNames(series)).toEqual(["right (3 cycles)", "earlier visit, right"]);
    expect((series[3] as { lineStyle: { type: string } }).lineStyle.type).toBe("dashed");
  });
});

describe("band series in ECharts", () => {
  // Regression: with ECharts' default stack strategy a band below zero was drawn from zero.
  it("draws a band wholly below zero around its mean", () => {
    const below = { mean_deg: Array.from({ length: 101 }, (_, i) => -30 + i / 10), sd_deg: Array(101).fill(2) };
    const chart = init(null, null, { renderer: "svg", ssr: true, width: 400, height: 300 });
    chart.setOption({ animation: false, grid: { top: 10, bottom: 10, left: 10, right: 10 }, xAxis: { type: "value" },
                      yAxis: { type: "value", scale: true }, series: bandSeries("left", below, { color: "#d62728" }) });
    // The value axis' ends: the values at the grid's top and bottom pixels.
    const high = chart.convertFromPixel({ yAxisIndex: 0 }, 10) as number;
    const low = chart.convertFromPixel({ yAxisIndex: 0 }, 290) as number;
    chart.dispose();
    expect(low).toBeLessThanOrEqual(-32);
    expect(high).toBeGreaterThanOrEqual(-18);
    expect(high).toBeLessThan(-10);
  });
});
