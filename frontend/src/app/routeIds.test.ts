import { describe, expect, it } from "vitest";
import { parseId } from "./routeIds";

describe("route ids", () => {
  it("accepts positive integers only", () => {
    expect(parseId("12")).toBe(12);
    for (const bad of ["abc", "0", "-1", "1.5", "1e3", "", undefined, "99999999999999999"]) expect(parseId(bad)).toBeNull();
  });
});
