import { describe, expect, it } from "vitest";
import { formatReviewState, parseReviewState, toggleMarker, validateReviewState } from "./urlState";

const limits = { frameCount: 180, markerNames: ["RASIS", "LASIS", "C7"], cameraNames: ["cam01", "cam03"] };

describe("review URL state", () => {
  it("round-trips a shared link", () => {
    const search = "frame=40&camera=cam03&markers=RASIS%2CLASIS&speed=0.5";
    const { state, notes } = validateReviewState(search, limits);
    expect(state).toEqual({ frame: 40, camera: "cam03", markers: ["RASIS", "LASIS"], speed: 0.5 });
    expect(notes).toEqual([]);
    expect(parseReviewState(formatReviewState(state), limits)).toEqual(state);
  });

  it("leaves defaults out of the URL", () => {
    expect(formatReviewState({ frame: 0, camera: null, markers: [], speed: 1 })).toBe("");
  });

  it("drops a marker the trial lacks, keeps the others, and says so", () => {
    const { state, notes } = validateReviewState("markers=RASIS,LFAL,C7", limits);
    expect(state.markers).toEqual(["RASIS", "C7"]);
    expect(notes).toEqual(['marker "LFAL" is not in this trial: left out of the selection']);
  });

  it("drops an unknown camera naming the cameras there are", () => {
    const { state, notes } = validateReviewState("camera=cam09", limits);
    expect(state.camera).toBeNull();
    expect(notes[0]).toContain('camera "cam09" is not a camera of this trial (it has cam01, cam03)');
  });

  it("notes malformed values and falls back to defaults", () => {
    const { state, notes } = validateReviewState("frame=-3&speed=7&camera=%3Cscript%3E&markers=RASIS,,a%20b,RASIS", limits);
    expect(state).toEqual({ frame: 0, camera: null, markers: ["RASIS"], speed: 1 });
    expect(notes).toHaveLength(4);
    expect(notes[0]).toMatch(/frame "-3" is not a frame number/);
    expect(notes.join(" ")).toMatch(/speed "7" is not offered/);
    expect(validateReviewState("frame=abc").notes[0]).toMatch(/"abc" is not a frame number/);
    expect(validateReviewState("frame=1.5").state.frame).toBe(0);
  });

  it("clamps a frame past the end to the last frame, with a note", () => {
    const { state, notes } = validateReviewState("frame=500", limits);
    expect(state.frame).toBe(179);
    expect(notes[0]).toMatch(/past the trial's last frame \(179\)/);
  });

  it("shortens a very long bad part in its note", () => {
    const { notes } = validateReviewState(`camera=${"x".repeat(200)}`, limits);
    expect(notes[0].length).toBeLessThan(120);
  });

  it("toggles a marker in and out of the selection", () => {
    const start = parseReviewState("markers=RASIS");
    const added = toggleMarker(start, "C7");
    expect(added.markers).toEqual(["RASIS", "C7"]);
    expect(toggleMarker(added, "RASIS").markers).toEqual(["C7"]);
  });
});
