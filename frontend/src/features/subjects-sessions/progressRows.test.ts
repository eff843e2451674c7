import { describe, expect, it } from "vitest";
import { cameraRows, detectionSecondsLeft, formatTimeLeft, runningDetection, secondsLeft, type DetectionProgress } from "./progressRows";

describe("secondsLeft", () => {
  const started = "2026-12-17T06:00:00Z";
  const now = Date.parse(started) + 30_000;
  it("extrapolates the pace so far", () => {
    expect(secondsLeft({ status: "running", progress: 0.25, started_at: started }, now)).toBeCloseTo(90, 9);
  });
  it("says nothing before there is progress to judge, or once the job ended", () => {
    expect(secondsLeft({ status: "running", progress: 0.01, started_at: started }, now)).toBeNull();
    expect(secondsLeft({ status: "succeeded", progress: 1, started_at: started }, now)).toBeNull();
    expect(secondsLeft({ status: "queued", progress: 0, started_at: null }, now)).toBeNull();
  });
});

describe("formatTimeLeft", () => {
  it("rounds seconds up, and says minutes from 90 s on", () => {
    expect(formatTimeLeft(4.2)).toBe("about 5 s left");
    expect(formatTimeLeft(89.5)).toBe("about 90 s left");
    expect(formatTimeLeft(90)).toBe("about 2 min left");
    expect(formatTimeLeft(601)).toBe("about 11 min left");
  });
  it("never counts below zero", () => {
    expect(formatTimeLeft(-3)).toBe("about 0 s left");
  });
});

const detection: DetectionProgress = {
  cameras: [
    { camera: "cam_01", frames_done: 40, frame_count: 100 },
    { camera: "cam_02", frames_done: 100, frame_count: 100 },
    { camera: "cam_03", frames_done: 0, frame_count: 0 },
  ],
  frames_per_s: 50,
  seconds_left: 6,
};

describe("cameraRows", () => {
  it("gives each camera's share of its frames, and waits for a camera not reported yet", () => {
    expect(cameraRows(detection)).toEqual([
      { camera: "cam_01", framesDone: 40, frameCount: 100, fraction: 0.4, label: "40 / 100 frames" },
      { camera: "cam_02", framesDone: 100, frameCount: 100, fraction: 1, label: "100 / 100 frames" },
      { camera: "cam_03", framesDone: 0, frameCount: 0, fraction: 0, label: "waiting" },
    ]);
  });
});

describe("runningDetection", () => {
  it("is the detection progress only while the job runs its detect stage", () => {
    expect(runningDetection({ status: "running", stage: "detect", detection_progress: detection })).toBe(detection);
    expect(runningDetection({ status: "failed", stage: "detect", detection_progress: detection })).toBeNull();
    expect(runningDetection({ status: "running", stage: "triangulate", detection_progress: null })).toBeNull();
    expect(runningDetection({ status: "running", stage: "detect", detection_progress: null })).toBeNull();
  });
});

describe("detectionSecondsLeft", () => {
  const written = "2026-12-17T06:00:00Z";
  it("counts down from the worker's estimate since it was written", () => {
    expect(detectionSecondsLeft(detection, written, Date.parse(written) + 2_500)).toBeCloseTo(3.5, 9);
    expect(detectionSecondsLeft(detection, written, Date.parse(written) + 60_000)).toBe(0);
  });
  it("has no estimate while the worker has none", () => {
    expect(detectionSecondsLeft({ ...detection, seconds_left: null, frames_per_s: null }, written, Date.parse(written))).toBeNull();
  });
});
