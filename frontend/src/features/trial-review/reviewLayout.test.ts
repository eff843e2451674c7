import { describe, expect, it } from "vitest";
import { chartChoice, markerGroups } from "./reviewLayout";

describe("chartChoice", () => {
  it("charts every selected marker up to the limit, with no notice", () => {
    const selected = ["RASIS", "LASIS", "RPSIS", "LPSIS", "RFLE", "LFLE", "RFAL", "LFAL"];
    expect(chartChoice(selected, 12)).toEqual({ charted: selected, leftOut: [], notice: null });
  });

  it("names the markers beyond the limit and says how many fit", () => {
    const choice = chartChoice(["A", "B", "C", "D", "E"], 3);
    expect(choice.charted).toEqual(["A", "B", "C"]);
    expect(choice.leftOut).toEqual(["D", "E"]);
    expect(choice.notice).toBe("5 markers are selected and 3 charts fit on this page: D, E are not charted. Deselect some markers to chart them.");
    expect(chartChoice(["A", "B"], 1).notice).toContain("B is not charted");
  });
});

describe("markerGroups", () => {
  it("groups detected keypoints and augmented markers, each in the trial's order", () => {
    const sources = { Nose: "detected", RHip: "detected", RASIS: "augmented", LASIS: "augmented" } as const;
    expect(markerGroups(["RASIS", "Nose", "LASIS", "RHip"], sources)).toEqual([
      { title: "Detected keypoints", names: ["Nose", "RHip"] },
      { title: "Augmented markers", names: ["RASIS", "LASIS"] },
    ]);
  });

  it("puts markers missing from the sources in their own group", () => {
    expect(markerGroups(["Nose", "X"], { Nose: "detected" })).toEqual([
      { title: "Detected keypoints", names: ["Nose"] }, { title: "Other markers", names: ["X"] },
    ]);
  });

  it("is one plain group without sources or with a single source", () => {
    expect(markerGroups(["RASIS", "LASIS"], undefined)).toEqual([{ title: "Markers", names: ["RASIS", "LASIS"] }]);
    expect(markerGroups(["RASIS"], { RASIS: "augmented" })).toEqual([{ title: "Markers", names: ["RASIS"] }]);
  });
});
