import { describe, expect, it } from "vitest";
import { boxRows, extent, frameQuality, gapRanges, linePath, linearScale, markerSeries, type MarkersDocument } from "./plotData";

const doc: MarkersDocument = {
  names: ["RASIS", "LASIS"],
  frame_rate: 50,
  time_s: [0, 0.02, 0.04, 0.06],
  positions_mm: [
    [[1, 2, 3], [10, 20, 30]],
    [null, [11, 21, 31]],
    [null, [12, 22, 32]],
    [[4, 5, 6], null],
  ],
  ray_count: [[3, 5], [0, 4], [0, 6], [2, 0]],
  max_ray_distance_mm: [[1.5, 2.5], [null, 4], [null, 3], [9, null]],
};

describe("markerSeries", () => {
  it("splits one marker into x, y, z with its gaps", () => {
    const s = markerSeries(doc, "RASIS");
    expect(s.x).toEqual([1, null, null, 4]);
    expect(s.z).toEqual([3, null, null, 6]);
    expect(s.gaps).toEqual([{ start: 1, end: 2 }]);
  });

  it("names the markers it has when asked for another", () => {
    expect(() => markerSeries(doc, "C7")).toThrow(/RASIS, LASIS/);
  });
});

describe("gapRanges", () => {
  it("finds runs at the start, middle and end", () => {
    expect(gapRanges([null, 1, NaN, null, 2, null])).toEqual([{ start: 0, end: 0 }, { start: 2, end: 3 }, { start: 5, end: 5 }]);
    expect(gapRanges([1, 2])).toEqual([]);
    expect(gapRanges([])).toEqual([]);
  });
});

describe("frameQuality", () => {
  it("averages reconstructed ray counts and takes the largest maxRayDistance", () => {
    const q = frameQuality(doc, [])!;
    expect(q.rayCount).toEqual([4, 4, 6, 2]);
    expect(q.maxRayDistanceMm).toEqual([2.5, 4, 3, 9]);
  });

  it("uses only the selected markers", () => {
    const q = frameQuality(doc, ["RASIS"])!;
    expect(q.rayCount).toEqual([3, null, null, 2]);
    expect(q.maxRayDistanceMm).toEqual([1.5, null, null, 9]);
  });

  it("is null without diagnostics", () => {
    expect(frameQuality({ ...doc, ray_count: undefined }, [])).toBeNull();
  });
});

describe("scales and paths", () => {
  it("extent skips gaps and widens a constant", () => {
    expect(extent([[3, null, -1], [7]])).toEqual([-1, 7]);
    expect(extent([[2, 2]])).toEqual([1.5, 2.5]);
    expect(extent([[null]])).toEqual([0, 1]);
  });

  it("linearScale maps the ends of the domain onto the range", () => {
    const s = linearScale([0, 10], [100, 0]);
    expect(s(0)).toBe(100);
    expect(s(10)).toBe(0);
    expect(s(2.5)).toBe(75);
  });

  it("linePath lifts the pen over gaps", () => {
    expect(linePath([1, 2, null, 4], (i) => i * 10, (v) => v)).toBe("M0.0,1.0L10.0,2.0M30.0,4.0");
  });
});

describe("boxRows", () => {
  it("keeps markers with errors, largest median first", () => {
    const stats = (median: number) => ({ count: 5, mean_mm: median + 1, median_mm: median, min_mm: 0, q1_mm: median - 1,
                                         q3_mm: median + 1, max_mm: median + 5 });
    const rows = boxRows({ A: stats(3), B: stats(8), C: { ...stats(1), count: 0, median_mm: null } });
    expect(rows.map((r) => r.label)).toEqual(["B", "A"]);
    expect(rows[0]).toEqual({ label: "B", min: 0, q1: 7, median: 8, q3: 9, max: 13, mean: 9 });
  });
});
