import { describe, expect, it } from "vitest";
import { ApiError, asProblem, fieldErrors } from "./problem";

describe("fieldErrors", () => {
  it("puts each validation message under its form field", () => {
    const problem = { type: "validation-error", title: "Invalid request", status: 422, detail: "height_m, code",
      errors: [
        { loc: ["body", "height_m"], field: "body.height_m", msg: "Input should be less than 3", type: "less_than", ctx: { lt: 3 } },
        { loc: ["body", "code"], field: "body.code", msg: "String should have at least 1 character", type: "string_too_short", ctx: { min_length: 1 } },
        { loc: ["body", "code"], field: "body.code", msg: "String should match pattern" },
        { loc: ["body"], field: "body", msg: "Field required" },
      ] };
    expect(fieldErrors(problem)).toEqual({
      height_m: "Height is in metres: between 0.3 and 3 m.",
      code: "Code cannot be empty. Code: String should match pattern",
      "": "Field required",
    });
  });

  it("is empty for problems without field errors", () => {
    expect(fieldErrors({ type: "conflict", title: "Conflict", status: 409, detail: "code taken" })).toEqual({});
    expect(fieldErrors(null)).toEqual({});
  });
});

describe("asProblem", () => {
  it("keeps API problems and turns network failures into one", () => {
    const problem = { type: "not-found", title: "Not found", status: 404, detail: "trial 9 not found" };
    expect(asProblem(new ApiError(problem))).toBe(problem);
    const network = asProblem(new TypeError("Failed to fetch"));
    expect(network.type).toBe("network-error");
    expect(network.detail).toMatch(/Failed to fetch/);
  });
});
