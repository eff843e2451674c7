import { describe, expect, it } from "vitest";
import { formatReviewState, parseReviewState, toggleMarker } from "./urlState";

describe("review URL state", () => {
  it("round-trips a shared link", () => {
    const search = "frame=40&camera=cam03&markers=RASIS%2CLASIS&speed=0.5";
    const state = parseReviewState(search);
    expect(state).toEqual({ frame: 40, camera: "cam03", markers: ["RASIS", "LASIS"], speed: 0.5 });
    expect(parseReviewState(formatReviewState(state))).toEqual(state);
  });

  it("leaves defaults out of the URL", () => {
    expect(formatReviewState({ frame: 0, camera: null, markers: [], speed: 1 })).toBe("");
  });

  it("falls back to defaults for malformed values", () => {
    expect(parseReviewState("frame=-3&speed=7&camera=%3Cscript%3E&markers=RASIS,,a%20b,RASIS")).toEqual(
      { frame: 0, camera: null, markers: ["RASIS"], speed: 1 });
    expect(parseReviewState("frame=abc").frame).toBe(0);
  });

  it("clamps the frame to the trial", () => {
    expect(parseReviewState("frame=500", 180).frame).toBe(179);
  });

  it("toggles a marker in and out of the selection", () => {
    const start = parseReviewState("markers=RASIS");
    const added = toggleMarker(start, "C7");
    expect(added.markers).toEqual(["RASIS", "C7"]);
    expect(toggleMarker(added, "RASIS").markers).toEqual(["C7"]);
  });
});
