import { describe, expect, it } from "vitest";
import fixture from "./__fixtures__/kinematics.json";
import type { KinematicsDocument } from "../../api/types";
import { statText } from "../../components/figures";
import { coordinateLabel, cycleCount, expectedErrorSource, expectedErrorText, headingOffsetDeg, headingText, noCycleSentence, parameterLabel, relativeDeg } from "./kinematicsData";

const doc = fixture as unknown as KinematicsDocument;

describe("labels", () => {
  it("names coordinates and sides", () => {
    expect(coordinateLabel("knee_angle_r")).toBe("knee angle (right)");
    expect(coordinateLabel("pelvis_tilt")).toBe("pelvis tilt");
  });
  it("writes spatiotemporal figures with their spread", () => {
    expect(statText(doc.gait!.spatiotemporal!.right!.cadence_steps_per_min, 1)).toBe("110.2 ± 2.1 (n = 3)");
    expect(statText(null)).toBe("—");
    expect(statText(1.234)).toBe("1.23");
  });
});

describe("parameterLabel", () => {
  it("writes units as units, not as words", () => {
    expect(parameterLabel("speed_m_s")).toBe("Walking speed (m/s)");
    expect(parameterLabel("stance_share_percent")).toBe("Stance (% of the cycle)");
    expect(parameterLabel("something_new")).toBe("something new");
  });
});

describe("headingOffsetDeg and relativeDeg", () => {
  it("takes the walking direction out of pelvis rotation (issue 30: −97…−87° shown for a straight walk)", () => {
    const walk = [-97, -92, -87, -92, null];
    const offset = headingOffsetDeg(walk)!;
    expect(offset).toBeCloseTo(-92, 6);
    expect(walk.map((v) => relativeDeg(v, offset))).toEqual([expect.closeTo(-5, 6), expect.closeTo(0, 6), expect.closeTo(5, 6), expect.closeTo(0, 6), null]);
  });

  it("averages headings across ±180° on the circle", () => {
    expect(Math.abs(headingOffsetDeg([179, -179])!)).toBeCloseTo(180, 6);
    expect(relativeDeg(-179, 179)).toBeCloseTo(2, 6);
    expect(headingOffsetDeg([null, Number.NaN])).toBeNull();
  });
});

describe("a walk without a complete cycle", () => {
  const doc = fixture as unknown as KinematicsDocument;
  it("counts the cycles of the fixture's curves, and none where no side has one", () => {
    expect(cycleCount(doc.gait.curves)).toBeGreaterThan(0);
    const empty = { knee_angle: { right: { ...doc.gait.curves.knee_angle.right!, cycles: 0 }, left: null } };
    expect(cycleCount(empty)).toBe(0);
    expect(cycleCount({})).toBe(0);
  });
  it("names the heel strikes found per side", () => {
    const events = { ...doc.gait.events!, right: { heel_strike_s: [1.15], toe_off_s: [0.25] }, left: { heel_strike_s: [], toe_off_s: [1.38] } };
    expect(noCycleSentence(events)).toBe("No complete gait cycle in this trial: a cycle runs from one heel strike to the next of the same foot, and the heel strikes found are 1 right (at 1.15 s), 0 left. The joint angles over time are below.");
    expect(noCycleSentence(null)).toContain("heel strikes found are none");
  });
});

describe("the expected error beside each angle", () => {
  const error: KinematicsDocument["expected_error"] = {
    measured: true, mean_rmse_deg: 3.32, method: "temporal", note: "Benchmark figures, not this lab's.",
    source: "docs/benchmarks.md, 'Kinematics: expected error per coordinate': SIMULATED video of rris-walking.tsv",
    per_coordinate: { knee_angle_r: { rmse_deg: 2.89, bias_deg: -1.92, recording: "biobuddy-right-hip.c3d" },
                      knee_angle_l: { rmse_deg: 3.15, bias_deg: 1.75, recording: "rris-walking.tsv" } },
  };
  it("shows RMSE and mean offset per coordinate, a dash where not measured", () => {
    expect(expectedErrorText(error, "knee_angle_r")).toBe("2.9 / −1.9");
    expect(expectedErrorText(error, "knee_angle_l")).toBe("3.1 / +1.8");
    expect(expectedErrorText(error, "subtalar_angle_r")).toBe("—");
    expect(expectedErrorText(undefined, "knee_angle_r")).toBe("—");
  });
  it("names where the figures come from, or why there are none", () => {
    expect(expectedErrorSource(error)).toMatch(/temporal triangulation: docs\/benchmarks.md.*rris-walking.tsv\. Benchmark figures/);
    expect(expectedErrorSource({ ...error, measured: false, note: "Not measured for the body25b marker set." }))
      .toBe("Not measured for the body25b marker set.");
    expect(expectedErrorSource(undefined)).toMatch(/process the trial again/);
  });
});

describe("headingText", () => {
  it("says how the trial was turned to its direction of progression, or that it was not", () => {
    expect(headingText({ rotation_deg: 89.7, source: "travel", travel_m: 3.21 })).toMatch(/^The trial was turned 90° about the vertical before scaling and IK, from its pelvis’s travel of 3\.2 m/);
    expect(headingText({ rotation_deg: -88.2, source: "facing", travel_m: 0.05 })).toContain("turned -88° about the vertical before scaling and IK, from its pelvis’s facing");
    expect(headingText({ rotation_deg: 0, source: "none", travel_m: 0.1 })).toContain("was not turned");
    expect(headingText(undefined)).toBe("");
    expect(headingText(null)).toBe("");
  });
});
