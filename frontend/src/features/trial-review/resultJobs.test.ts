import { describe, expect, it } from "vitest";
import { resultJobsNote } from "./resultJobs";

describe("resultJobsNote", () => {
  it("says nothing when every result comes from one job or nothing is known", () => {
    expect(resultJobsNote(undefined)).toBeNull();
    expect(resultJobsNote({})).toBeNull();
    expect(resultJobsNote({ markers: 3, joint_centres: 3, report: 3 })).toBeNull();
  });

  it("names each job's results, the newest job first", () => {
    expect(resultJobsNote({ markers: 14, joint_centres: 12, report: 12, kinematics: 15 })).toBe(
      "These results come from different jobs: the kinematics from job 15; the markers from job 14; the joint " +
        "centres, report and its plots from job 12. A later job that ran other stages or another method leaves " +
        "the earlier results in place; process the trial again for one consistent set.",
    );
  });
});
