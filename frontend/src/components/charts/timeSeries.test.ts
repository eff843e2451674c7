import { describe, expect, it } from "vitest";
import { frameAt, gapSpans, timePoints } from "./timeSeries";

// Four frames at 50 Hz.
const time_s = [0, 0.02, 0.04, 0.06];

describe("chart data", () => {
  it("interleaves times with values and keeps gaps as NaN", () => {
    expect([...timePoints(time_s, [1, NaN, null, 4])]).toEqual([0, 1, 0.02, NaN, 0.04, NaN, 0.06, 4]);
    expect([...timePoints([0, 1], [null, 2])]).toEqual([0, NaN, 1, 2]);
  });

  it("shades a gap over its whole frames", () => {
    const [[start, end]] = gapSpans([{ start: 1, end: 2 }], time_s, 50);
    expect(start).toBeCloseTo(0.01, 12);
    expect(end).toBeCloseTo(0.05, 12);
  });

  it("finds the frame nearest a time", () => {
    expect(frameAt(time_s, -1)).toBe(0);
    expect(frameAt(time_s, 0.029)).toBe(1);
    expect(frameAt(time_s, 0.031)).toBe(2);
    expect(frameAt(time_s, 9)).toBe(3);
    const long = Array.from({ length: 30_000 }, (_, i) => i / 50);
    expect(frameAt(long, 412.345)).toBe(20617);
  });
});
