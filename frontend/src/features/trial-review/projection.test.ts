import { describe, expect, it } from "vitest";
import fixture from "./__fixtures__/opencv-projections.json";
import { projectFrame, projectPoint, rodrigues, type CameraModel } from "./projection";

describe("projectPoint against OpenCV's projectPoints", () => {
  for (const c of fixture.cases) {
    it(`matches OpenCV ${fixture.opencv} for ${c.camera.name} to 1e-6 px`, () => {
      c.points_mm.forEach((point, i) => {
        const px = projectPoint(c.camera as CameraModel, point);
        expect(px).not.toBeNull();
        expect(px![0]).toBeCloseTo(c.pixels[i][0], 6);
        expect(px![1]).toBeCloseTo(c.pixels[i][1], 6);
      });
    });
  }
});

const camera: CameraModel = {
  name: "front", size_px: [1920, 1200], matrix: [[1500, 0, 960], [0, 1500, 600], [0, 0, 1]],
  distortion: [0, 0, 0, 0, 0], rotation: [0, 0, 0], translation_m: [0, 0, 5], fisheye: false,
};

describe("projectPoint by hand", () => {
  it("puts a point on the optical axis at the principal point", () => {
    expect(projectPoint(camera, [0, 0, 0])).toEqual([960, 600]);
  });

  it("scales by f / z (1 m right at 5 m: 300 px)", () => {
    const [u, v] = projectPoint(camera, [1000, 0, 0])!;
    expect(u).toBeCloseTo(1260, 9);
    expect(v).toBeCloseTo(600, 9);
  });

  it("returns null for missing points and points behind the camera", () => {
    expect(projectPoint(camera, null)).toBeNull();
    expect(projectPoint(camera, [0, null, 0])).toBeNull();
    expect(projectPoint(camera, [0, 0, -6000])).toBeNull();
  });

  it("rodrigues of a quarter turn about z maps x to y", () => {
    const R = rodrigues([0, 0, Math.PI / 2]);
    expect(R[1][0]).toBeCloseTo(1, 12);
    expect(R[0][1]).toBeCloseTo(-1, 12);
    expect(R[2][2]).toBeCloseTo(1, 12);
  });

  it("projectFrame leaves out the markers the camera cannot see", () => {
    const points = projectFrame(camera, ["A", "B", "C"], [[0, 0, 0], null, [0, 0, -9000]]);
    expect(points).toEqual([{ label: "A", x: 960, y: 600 }]);
  });
});
