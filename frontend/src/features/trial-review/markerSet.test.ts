import { describe, expect, it } from "vitest";
import { markerSetOf } from "./markerSet";

describe("markerSetOf", () => {
  it("takes the report's marker_set as it is", () => {
    const declared = { kind: "augmented" as const, detector: "mediapipe", augmenter: { name: "LSTM v0.3", sha256: "ab" },
                       reason: "augmented from wild keypoints", sources: { RASIS: "augmented" as const } };
    expect(markerSetOf(declared, ["nose"], undefined)).toBe(declared);
  });

  it("calls COCO-WholeBody names wild keypoints of MediaPipe", () => {
    const set = markerSetOf(undefined, ["nose", "left_shoulder", "right_shoulder", "left_hip", "right_hip"], undefined);
    expect(set.kind).toBe("wild");
    expect(set.detector).toBe("mediapipe");
    expect(set.reason).toMatch(/not the anatomical landmarks/);
  });

  it("calls RRIS40 names from uploaded detections anatomical", () => {
    const set = markerSetOf(null, ["RASIS", "LASIS", "C7"], {});
    expect(set).toMatchObject({ kind: "anatomical", detector: "uploaded" });
    expect(markerSetOf(null, ["RASIS"], { detector: "model:3" }).reason).toContain("model:3");
  });
});
