import { readFileSync } from "node:fs";
import { describe, expect, it } from "vitest";
import { decodeMarkers } from "./markerColumns";
import { timePoints } from "../../components/charts/timeSeries";
import { boxRows, frameQuality, gapRanges, markerSeries, sortErrorRows } from "./plotData";

// Written by the service's writer (__fixtures__/make_markers_f32.py): RASIS missing at frames 1–2, LASIS at 3.
const bytes = readFileSync(new URL("./__fixtures__/markers.f32", import.meta.url));
const doc = decodeMarkers(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));

describe("markerSeries", () => {
  it("splits one marker into x, y, z with its gaps", () => {
    const s = markerSeries(doc, "RASIS");
    expect([...s.x]).toEqual([1, NaN, NaN, 4]);
    expect([...s.z]).toEqual([3, NaN, NaN, 6]);
    expect(s.gaps).toEqual([{ start: 1, end: 2 }]);
    expect([...markerSeries(doc, "LASIS").y]).toEqual([20, 21, 22, NaN]);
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
    expect([...q.rayCount]).toEqual([4, 4, 6, 2]);
    expect([...q.maxRayDistanceMm]).toEqual([2.5, 4, 3, 9]);
  });

  it("uses only the selected markers", () => {
    const q = frameQuality(doc, ["RASIS"])!;
    expect([...q.rayCount]).toEqual([3, NaN, NaN, 2]);
    expect([...q.maxRayDistanceMm]).toEqual([1.5, NaN, NaN, 9]);
  });

  it("is null without diagnostics", () => {
    expect(frameQuality({ ...doc, rayCount: null }, [])).toBeNull();
  });
});

describe("chart data", () => {
  it("plots a marker's axis with its gaps broken", () => {
    expect([...timePoints(doc.time_s, markerSeries(doc, "RASIS").x)]).toEqual([0, 1, 0.02, NaN, 0.04, NaN, 0.06, 4]);
  });
});

describe("sortErrorRows", () => {
  const stat = (mean: number | null, std: number | null) => ({ count: 1, mean_mm: mean, median_mm: mean, min_mm: 0, q1_mm: 0,
                                                                 q3_mm: 0, max_mm: 0, std_mm: std, coverage: 1 });
  const table = { C7: stat(5, 2), RASIS: stat(9, 1), LASIS: stat(null, null), RPSIS: stat(5, 3) };
  it("sorts by a figure either way, missing values last, ties by name", () => {
    expect(sortErrorRows(table, "mean_mm", true).map((r) => r.label)).toEqual(["RASIS", "C7", "RPSIS", "LASIS"]);
    expect(sortErrorRows(table, "mean_mm", false).map((r) => r.label)).toEqual(["C7", "RPSIS", "RASIS", "LASIS"]);
    expect(sortErrorRows(table, "std_mm", false).map((r) => r.label)).toEqual(["RASIS", "C7", "RPSIS", "LASIS"]);
  });
  it("sorts by name", () => {
    expect(sortErrorRows(table, "label", false).map((r) => r.label)).toEqual(["C7", "LASIS", "RASIS", "RPSIS"]);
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
