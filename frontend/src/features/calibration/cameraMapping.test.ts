import { describe, expect, it } from "vitest";
import { cameraMapping } from "./cameraMapping";

describe("cameraMapping", () => {
  it("names each camera the file spelled otherwise, and says so when none was", () => {
    expect(cameraMapping([{ name: "cam01", file_name: "cam_01" }, { name: "cam02", file_name: "cam_02" }]))
      .toBe("cam_01 → cam01, cam_02 → cam02");
    expect(cameraMapping([{ name: "cam01" }, { name: "cam02", file_name: null }])).toBe("same names");
    expect(cameraMapping([{ name: "cam01", file_name: "cam01" }, { name: "b", file_name: "B" }])).toBe("B → b");
  });
});
