import { describe, expect, it } from "vitest";
import { pageTitle } from "./pageTitle";

describe("pageTitle", () => {
  it("names the page before the app", () => {
    expect(pageTitle("Review · walk 1")).toBe("Review · walk 1 · anatomocap");
  });

  it("is the app's name alone when the page has nothing to say", () => {
    expect(pageTitle("  ")).toBe("anatomocap");
    expect(pageTitle(null)).toBe("anatomocap");
  });
});
