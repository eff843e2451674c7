import { describe, expect, it } from "vitest";
import { createHash } from "node:crypto";
import { checkFile, chunkRanges, fileSha256, formatBytes } from "./upload";

describe("checkFile", () => {
  it("accepts detections .npz and videos", () => {
    expect(checkFile("detections", { name: "detections.npz", size: 10, type: "" })).toBeNull();
    expect(checkFile("video", { name: "cam01.MP4", size: 10, type: "" })).toBeNull();
    expect(checkFile("video", { name: "clip", size: 10, type: "video/webm" })).toBeNull();
  });

  it("names what is wrong with unsupported, empty and too large files", () => {
    expect(checkFile("detections", { name: "walk.c3d", size: 10, type: "" })).toMatch(/not 2D detections/);
    expect(checkFile("video", { name: "notes.txt", size: 10, type: "text/plain" })).toMatch(/not a video/);
    expect(checkFile("video", { name: "cam01.mp4", size: 0, type: "video/mp4" })).toMatch(/empty/);
    expect(checkFile("detections", { name: "d.npz", size: 2048, type: "" }, { detections: 1024, video: 1, calibration: 1, wand: 1 }))
      .toBe("d.npz is 2.0 KiB; the service takes at most 1.0 KiB");
  });

  it("refuses a video chosen as a calibration or a wand recording, naming what is wanted", () => {
    expect(checkFile("calibration", { name: "cam01.mp4", size: 10, type: "video/mp4" })).toMatch(/not a calibration: choose a Pose2Sim\/anipose .toml or a Qualisys .qca.txt/);
    expect(checkFile("wand", { name: "cam01.mp4", size: 10, type: "video/mp4" })).toMatch(/not a wand recording/);
    expect(checkFile("calibration", { name: "c.toml", size: 3 << 20, type: "" })).toMatch(/3.0 MiB; the service takes at most 1.0 MiB/);
    expect(checkFile("calibration", { name: "Calib.TOML", size: 100, type: "" })).toBeNull();
    expect(checkFile("calibration", { name: "Calib.qca.txt", size: 100, type: "text/plain" })).toBeNull();
    expect(checkFile("calibration", { name: "notes.txt", size: 100, type: "text/plain" })).toMatch(/not a calibration/);
  });
});

describe("chunkRanges", () => {
  it("covers the file from the committed offset in whole chunks and a tail", () => {
    expect(chunkRanges(10, 0, 4)).toEqual([[0, 4], [4, 8], [8, 10]]);
    expect(chunkRanges(10, 8, 4)).toEqual([[8, 10]]);
    expect(chunkRanges(10, 10, 4)).toEqual([]);
  });
});

describe("formatBytes", () => {
  it("uses binary units", () => {
    expect(formatBytes(512)).toBe("512 B");
    expect(formatBytes(3 * 2 ** 20)).toBe("3.0 MiB");
  });
});

describe("fileSha256", () => {
  it("hashes across slices like node's crypto", async () => {
    const bytes = new Uint8Array(10_000).map((_, i) => (i * 7919) % 251);
    const expected = createHash("sha256").update(bytes).digest("hex");
    expect(await fileSha256(new Blob([bytes]), 4096)).toBe(expected);
  });
});
