import { createElement } from "react";
import { renderToStaticMarkup } from "react-dom/server";
import { describe, expect, it } from "vitest";
import fixture from "./__fixtures__/kinematics.json";
import type { KinematicsDocument } from "../../api/types";
import { StaticCheck } from "./StaticCheck";
import { signedText, staticCheck } from "./staticCheck";

const base = fixture as unknown as KinematicsDocument;

/** A summary scaled from a 0.39 s static trial (RRIS's length) whose right knee and ASIS width are beyond their limits. */
const bent: KinematicsDocument = {
  ...base,
  static: {
    ...base.static, source: "static-trial", description: "scaled from the session's static trial", start_s: 0, end_s: 0.39,
    measured_deg: { hip_flexion_r: 21.1, hip_flexion_l: 19.3, knee_angle_r: 31.2, knee_angle_l: 11.1, ankle_angle_r: 8.5, ankle_angle_l: null },
    solved_deg: { hip_flexion_r: -0.2, hip_flexion_l: 0.1, knee_angle_r: 0.5, knee_angle_l: 0.4, ankle_angle_r: 0.0, ankle_angle_l: -0.3 },
    pelvis_widths_mm: { static: { ASIS: 262.7, PSIS: 90.0 }, trial: { ASIS: 230.0, PSIS: 89.1 } },
    limits: { posture_deg: { hip_flexion: 30, knee_angle: 25, ankle_angle: 15 }, pelvis_mismatch_mm: 15, min_duration_s: 1 },
  },
  warnings: [
    { type: "static-too-short", detail: "The static trial lasts 0.39 s …", duration_s: 0.39, limit_s: 1 },
    { type: "static-markers-differ", detail: "…", marker: "ASIS", difference_mm: 32.7, limit_mm: 15 },
    { type: "bent-static", source: "measured", detail: "…", coordinate: "knee_angle_r", angle_deg: 31.2, limit_deg: 25 },
  ],
};

describe("staticCheck", () => {
  it("puts each measured value beside its limit and flags those a warning names", () => {
    const check = staticCheck(bent.static, bent.warnings)!;
    expect(check.durationS).toBeCloseTo(0.39, 6);
    expect(check).toMatchObject({ minDurationS: 1, tooShort: true });
    const knee = check.posture!.find((row) => row.joint === "knee_angle")!;
    expect(knee).toMatchObject({ label: "Knee flexion", limitDeg: 25, right: { measuredDeg: 31.2, solvedDeg: 0.5, beyond: true }, left: { measuredDeg: 11.1, beyond: false } });
    expect(check.posture!.find((row) => row.joint === "ankle_angle")!.left.measuredDeg).toBeNull();
    const [asis, psis] = check.pelvis!;
    expect(asis).toMatchObject({ width: "ASIS", limitMm: 15, beyond: true });
    expect(asis.differenceMm).toBeCloseTo(32.7, 6);
    expect(psis).toMatchObject({ width: "PSIS", beyond: false });
  });

  it("has nothing to check for a model scaled from the dynamic trial, and falls back to the warnings' limits", () => {
    expect(staticCheck({ ...bent.static, source: "dynamic-trial" }, [])).toBeNull();
    const old = staticCheck({ ...bent.static, limits: undefined }, bent.warnings)!;
    expect(old.posture!.find((row) => row.joint === "knee_angle")!.limitDeg).toBe(25);
    expect(old.posture!.find((row) => row.joint === "hip_flexion")!.limitDeg).toBeNull();
    expect(old.minDurationS).toBe(1);
    expect(staticCheck({ ...bent.static, source: "standing-window" }, [])!.minDurationS).toBeNull();
  });

  it("writes signs", () => {
    expect([signedText(12.34), signedText(-4), signedText(0), signedText(null)]).toEqual(["+12.3", "−4.0", "0.0", "—"]);
  });
});

describe("StaticCheck", () => {
  const html = renderToStaticMarkup(createElement(StaticCheck, { doc: bent }));
  const cells = (label: string) => {
    const row = html.split("<tr>").find((r) => r.includes(`<td>${label}</td>`))!;
    return [...row.matchAll(/<td[^>]*>(.*?)<\/td>/g)].map((m) => m[1].replace(/<[^>]+>/g, ""));
  };

  it("shows the measured posture with units and limits, the value beyond its limit marked", () => {
    expect(html).toContain("Right (°)");
    expect(cells("Knee flexion")).toEqual(["Knee flexion", "+31.2 beyond the limit", "+11.1", "±25", "+0.5 / +0.4"]);
    expect(cells("Ankle dorsiflexion")).toEqual(["Ankle dorsiflexion", "+8.5", "—", "±15", "0.0 / −0.3"]);
    expect(html.match(/data-beyond="true"/g)).toHaveLength(2);
  });

  it("shows the pelvis widths, static against trial, in mm, and the length against the 1 s minimum", () => {
    expect(html).toContain("Difference (mm)");
    expect(cells("ASIS")).toEqual(["ASIS", "262.7", "230.0", "+32.7 beyond the limit", "±15"]);
    expect(cells("PSIS")).toEqual(["PSIS", "90.0", "89.1", "+0.9", "±15"]);
    expect(html).toMatch(/data-testid="static-duration">0\.39 s \(at least 1 s\) — shorter than the least length/);
  });

  it("renders nothing for a model scaled from the dynamic trial", () => {
    expect(renderToStaticMarkup(createElement(StaticCheck, { doc: { ...bent, static: { ...bent.static, source: "dynamic-trial" } } }))).toBe("");
  });
});
