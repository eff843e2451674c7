import { describe, expect, it } from "vitest";
import { navSection } from "./navSection";

describe("navSection", () => {
  it("keeps Subjects highlighted on the pages under a subject: its sessions and trials", () => {
    for (const path of ["/subjects", "/subjects/3", "/sessions/7", "/trials/12", "/trials/12/review", "/trials/12/kinematics"]) {
      expect(navSection(path)).toBe("subjects");
    }
  });
  it("puts calibrations under rigs, and matches whole path segments only", () => {
    expect(navSection("/calibrations/4")).toBe("rigs");
    expect(navSection("/rigs")).toBe("rigs");
    expect(navSection("/admin")).toBe("admin");
    expect(navSection("/trialsx/1")).toBeNull();
    expect(navSection("/no-such-page")).toBeNull();
  });
});
