import { partialMatchKey } from "@tanstack/react-query";
import { describe, expect, it } from "vitest";
import { queryKeys } from "./queryKeys";

describe("query keys", () => {
  it("invalidating a list's prefix reaches each of its filters, and only that owner's", () => {
    const filter = { name: "walk", status: "", kind: "" };
    expect(partialMatchKey(queryKeys.trialList(3, filter), queryKeys.trials(3))).toBe(true);
    expect(partialMatchKey(queryKeys.trialList(3, filter), queryKeys.trials(4))).toBe(false);
    expect(partialMatchKey(queryKeys.sessionList(7, { condition: "", date_from: "", date_to: "" }), queryKeys.sessions(7))).toBe(true);
    expect(partialMatchKey(queryKeys.subjectList("P0"), queryKeys.subjects())).toBe(true);
  });

  it("keeps one resource's keys apart from another's", () => {
    const ofTrial = [queryKeys.trial(1), queryKeys.trialInputs(1), queryKeys.trialJobs(1), queryKeys.markers(1),
                     queryKeys.results(1), queryKeys.report(1), queryKeys.reportPlots(1), queryKeys.kinematics(1),
                     queryKeys.viewer(1), queryKeys.viewerPicks(1)];
    ofTrial.forEach((a, i) => ofTrial.forEach((b, j) => expect(partialMatchKey(a, b)).toBe(i === j)));
    expect(partialMatchKey(queryKeys.calibration(1), queryKeys.calibrations(1))).toBe(false);
    expect(partialMatchKey(queryKeys.calibrationReport(1), queryKeys.calibration(1))).toBe(false);
  });

  it("invalidating the session reports reaches every report, compared or not, and the subjects' trends", () => {
    for (const key of [queryKeys.sessionReport(5, null), queryKeys.sessionReport(5, 2), queryKeys.subjectTrend(9)]) {
      expect(partialMatchKey(key, queryKeys.sessionReports())).toBe(true);
      expect(partialMatchKey(key, queryKeys.session(5))).toBe(false);
    }
    expect(partialMatchKey(queryKeys.sessionReport(5, 2), queryKeys.sessionReport(5, null))).toBe(false);
  });
});
