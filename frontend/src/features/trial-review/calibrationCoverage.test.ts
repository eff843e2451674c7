import { describe, expect, it } from "vitest";
import { coverageNote } from "./calibrationCoverage";

const base = { n_points: 400, definition: "share of triangulated points with a ray through an uncovered cell" };

describe("coverageNote", () => {
  it("says nothing when every point is inside the covered regions or nothing is known", () => {
    expect(coverageNote(null)).toBeNull();
    expect(coverageNote(undefined)).toBeNull();
    expect(coverageNote({ ...base, share_uncovered: 0, n_uncovered: 0, per_marker: { RASIS: 0 } })).toBeNull();
    expect(coverageNote({ ...base, share_uncovered: null, n_uncovered: 0, per_marker: {} })).toBeNull();
  });

  it("names the share and the most affected markers first, with their frames", () => {
    const note = coverageNote({
      ...base, share_uncovered: 0.05, n_uncovered: 20,
      per_marker: { RASIS: 0.02, LFAL: 0.4, C7: null, RFCC: 0 },
      uncovered_frames: { LFAL: [[10, 19], [40, 40], [50, 52], [60, 61]], RASIS: [[3, 3]] },
    });
    expect(note?.text).toMatch(/^5\.0 % of the triangulated points \(20 of 400\)/);
    expect(note?.markers.map((m) => m.name)).toEqual(["LFAL", "RASIS"]);
    expect(note?.markers[0].frames).toBe("frames 10–19, 40, 50–52, …");
    expect(note?.markers[1].frames).toBe("frames 3");
  });
});
