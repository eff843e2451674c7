import { describe, expect, it } from "vitest";
import { placeLabels } from "./labelLayout";

const options = { charWidth: 12, lineHeight: 22, gap: 10, imageWidth: 1920, imageHeight: 1200 };
const overlap = (a: { left: number; top: number; width: number; height: number }, b: typeof a) =>
  a.left < b.left + b.width && b.left < a.left + a.width && a.top < b.top + b.height && b.top < a.top + a.height;

describe("placeLabels", () => {
  it("puts a lone label right of and above its point", () => {
    const [box] = placeLabels([{ label: "RASIS", x: 500, y: 500 }], options);
    expect(box.left).toBe(510);
    expect(box.top + box.height).toBe(490);
    expect(box.leader).toBe(false);
  });

  it("never overlaps labels of markers close together (pelvis markers a few px apart)", () => {
    const requests = ["RASIS", "LASIS", "RPSIS", "LPSIS", "RGT", "LGT", "C7", "STRN"].map((label, i) => ({ label, x: 900 + (i % 3) * 6, y: 600 + i * 4 }));
    const boxes = placeLabels(requests, options);
    for (let i = 0; i < boxes.length; i++) for (let j = i + 1; j < boxes.length; j++) expect(overlap(boxes[i], boxes[j])).toBe(false);
    expect(boxes.some((b) => b.leader)).toBe(true);
  });

  it("keeps labels inside the image at its edges", () => {
    const [box] = placeLabels([{ label: "RHEE", x: 1915, y: 3 }], options);
    expect(box.left + box.width).toBeLessThanOrEqual(1920);
    expect(box.top).toBeGreaterThanOrEqual(0);
  });
});
