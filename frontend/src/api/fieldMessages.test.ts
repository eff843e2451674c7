import { describe, expect, it } from "vitest";
import { issueWords } from "./fieldMessages";
import { fieldErrors } from "./problem";

describe("issueWords", () => {
  it("says the unit and the range of a height given in centimetres (issue 30: 172 → “Input should be less than 3”)", () => {
    expect(issueWords({ field: "height_m", msg: "Input should be less than 3", type: "less_than", ctx: { lt: 3 } }))
      .toBe("Height is in metres: between 0.3 and 3 m.");
    expect(issueWords({ field: "mass_kg", msg: "Input should be greater than 1", type: "greater_than", ctx: { gt: 1 } }))
      .toBe("Mass is in kilograms: between 1 and 500 kg.");
  });

  it("words an empty or missing field, and bounds of fields it does not know from the issue", () => {
    expect(issueWords({ field: "code", msg: "String should have at least 1 character", type: "string_too_short", ctx: { min_length: 1 } }))
      .toBe("Code cannot be empty.");
    expect(issueWords({ field: "condition", msg: "Field required", type: "missing" })).toBe("Condition is needed.");
    expect(issueWords({ field: "frame_rate", msg: "Input should be greater than 0", type: "greater_than", ctx: { gt: 0 } }))
      .toBe("Frame rate: more than 0.");
    expect(issueWords({ field: "height_m", msg: "Input should be a valid number", type: "float_parsing" }))
      .toBe("Height must be a number in metres.");
  });

  it("keeps the API's message, under the field's name, for issues it has no words for", () => {
    expect(issueWords({ field: "notes", msg: "something odd", type: "unheard_of" })).toBe("Notes: something odd");
  });
});

describe("fieldErrors", () => {
  it("puts the worded issues under their form fields", () => {
    const problem = { type: "validation-error", title: "Invalid request", status: 422, detail: "the request is not valid: height_m",
                      errors: [{ loc: ["body", "height_m"], field: "height_m", msg: "Input should be less than 3", type: "less_than", ctx: { lt: 3 } }] };
    expect(fieldErrors(problem)).toEqual({ height_m: "Height is in metres: between 0.3 and 3 m." });
  });
});
