import { describe, expect, it } from "vitest";
import { nextStep } from "./nextSteps";

describe("nextStep", () => {
  it("names the subject's measurements in words with units, from the problem's structured fields (issue 30)", () => {
    expect(nextStep({ type: "invalid-subject", field: "mass_kg" }))
      .toBe("Enter the subject's mass (kg) on the subject's page, then process the trial again.");
    expect(nextStep({ type: "invalid-subject", missing: ["height_m", "mass_kg"] }))
      .toBe("Enter the subject's height (m) and mass (kg) on the subject's page, then process the trial again.");
    expect(nextStep({ type: "invalid-subject", field: "height_m", value: 172 }))
      .toBe("Correct the subject's height (m) on the subject's page, then process the trial again.");
  });

  it("has a step for the failures of a job a clinician can meet, and none for types it does not know", () => {
    for (const type of ["invalid-video", "detection-failed", "no-person-detected", "invalid-detections", "no-static-pose",
                        "missing-markers", "kinematics-failed", "inputs-changed", "worker-lost", "invalid-calibration"]) {
      expect(nextStep({ type }), type).toMatch(/^[A-Z].*\.$/);
      expect(nextStep({ type }), type).not.toMatch(/_|\/api|`/);
    }
    expect(nextStep({ type: "never-heard-of" })).toBeNull();
  });
});
