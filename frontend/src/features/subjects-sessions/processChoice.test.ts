import { describe, expect, it } from "vitest";
import { cannotRun, choiceNotes, defaultChoice, failureSentence, methodDefault, methodOptions, missingInputs, processBody, stageLabel } from "./processChoice";

const measured = { height_m: 1.72, mass_kg: 68 };
const unmeasured = { height_m: 1.72, mass_kg: null };

describe("the processing dialog's choice", () => {
  it("turns joint angles on by default only when the subject has height and mass", () => {
    expect(defaultChoice(measured).parts.kinematics).toBe(true);
    expect(defaultChoice(unmeasured).parts.kinematics).toBe(false);
    expect(cannotRun("kinematics", unmeasured)).toBe("Enter the subject's height and mass to get joint angles.");
    expect(cannotRun("kinematics", measured)).toBeNull();
    expect(choiceNotes(defaultChoice(unmeasured), unmeasured)[0]).toMatch(/height and mass/);
  });
  it("makes the process request, joint angles bringing the anatomical markers", () => {
    expect(processBody(defaultChoice(measured))).toEqual({
      stages: ["triangulate", "augment", "joint_centres", "report", "export", "kinematics"],
      detector: "mediapipe", augmenter: "default", augment: "auto" });
    expect(processBody({ ...defaultChoice(measured), method: "strategic" }).method).toBe("strategic");
    const choice = defaultChoice(measured);
    const body = processBody({ ...choice, parts: { ...choice.parts, augment: false, report: false } });
    expect(body.stages).toEqual(["triangulate", "augment", "joint_centres", "export", "kinematics"]);
    expect(body.augment).toBe("auto");
    const none = processBody({ ...choice, parts: { augment: false, joint_centres: false, report: false, export: false, kinematics: false } });
    expect(none).toMatchObject({ stages: ["triangulate"], augment: "no" });
  });
});

describe("the triangulation method", () => {
  it("takes the service's default from its OpenAPI document and names it among the choices", () => {
    for (const value of ["temporal", "strategic"] as const) {
      const openapi = { components: { schemas: { ProcessIn: { properties: { method: { type: "string", default: value } } } } } };
      expect(methodDefault(openapi)).toBe(value);
      const options = methodOptions(methodDefault(openapi));
      expect(options.filter((o) => o.label.endsWith(" (default)")).map((o) => o.value)).toEqual([value]);
      expect(options.some((o) => o.value === "")).toBe(false);
    }
  });
  it("offers the service's default, unnamed, while the document is unknown", () => {
    expect(methodDefault(undefined)).toBeNull();
    expect(methodDefault({ components: { schemas: { ProcessIn: { properties: { method: { default: "dlt" } } } } } })).toBeNull();
    expect(methodOptions(null)[0]).toEqual({ value: "", label: "The service's default" });
  });
});

describe("sentences", () => {
  it("names the cameras still missing their video", () => {
    expect(missingInputs([], 4)).toBeNull();
    expect(missingInputs(["cam02", "cam03", "cam04"], 4)).toBe(
      "Still missing the videos of cam02, cam03 and cam04 (1 of 4 uploaded): upload them, or the 2D detections, to process the trial.");
    expect(missingInputs(["cam01", "cam02"], 2)).toMatch(/^Upload one video per camera/);
  });
  it("says which part failed and why, without stage names", () => {
    expect(stageLabel("kinematics")).toBe("Joint angles");
    expect(failureSentence("kinematics", { type: "invalid-subject", field: "mass_kg",
                                           detail: "Joint angles need the subject's mass (kg), which is not recorded" }))
      .toBe("Joint angles failed: joint angles need the subject's mass (kg), which is not recorded. "
            + "Enter the subject's mass (kg) on the subject's page, then process the trial again.");
    expect(failureSentence("report", { type: "x", detail: "no marker is visible" })).toBe("Quality report failed: no marker is visible.");
    expect(failureSentence("detect", { type: "no-person-detected", detail: "OpenCV found nobody" }))
      .toMatch(/^2D keypoints failed: OpenCV found nobody\. Check that the subject is in view/);
  });
});
