import { readFileSync } from "node:fs";
import { describe, expect, it } from "vitest";
import { decodeMarkers, framePositions, markerAxis } from "./markerColumns";

// Written by the service's writer (__fixtures__/make_markers_f32.py).
const bytes = readFileSync(new URL("./__fixtures__/markers.f32", import.meta.url));
const buffer = () => bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);

describe("decodeMarkers", () => {
  it("reads the service's document as typed arrays", () => {
    const doc = decodeMarkers(buffer());
    expect(doc.names).toEqual(["RASIS", "LASIS"]);
    expect(doc.frameRate).toBe(50);
    expect(doc.frameCount).toBe(4);
    expect(doc.metadata).toEqual({ simulated: true });
    expect([...doc.time_s]).toEqual([0, 0.02, 0.04, 0.06]);
    expect([...markerAxis(doc, 1, 0)]).toEqual([10, 11, 12, NaN]);
    expect([...doc.rayCount!]).toEqual([3, 0, 0, 2, 5, 4, 6, 0]);
    expect(doc.maxRayDistanceMm![0]).toBe(1.5);
  });

  it("gives a frame's positions, null where missing", () => {
    const doc = decodeMarkers(buffer());
    expect(framePositions(doc, 0)).toEqual([[1, 2, 3], [10, 20, 30]]);
    expect(framePositions(doc, 3)).toEqual([[4, 5, 6], null]);
  });

  it("refuses what is not this format, or is cut short", () => {
    expect(() => decodeMarkers(new TextEncoder().encode('{"names": []}').buffer)).toThrow(/not an anatomocap-markers-f32/);
    expect(() => decodeMarkers(buffer().slice(0, bytes.byteLength - 16))).toThrow(/cut short/);
  });
});
