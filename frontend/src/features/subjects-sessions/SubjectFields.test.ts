import { describe, expect, it } from "vitest";
import { numberFieldErrors, subjectBody, subjectForm } from "./SubjectFields";

describe("the subject's fields", () => {
  it("make the request body: decimal commas read, empty numbers as null, a stored subject's values as text", () => {
    const form = { ...subjectForm(), code: "S01", height_m: " 1,72 ", mass_kg: "", birth_year: "1984" };
    expect(subjectBody(form)).toEqual({ code: "S01", sex: null, height_m: 1.72, mass_kg: null, birth_year: 1984, notes: "" });
    expect(subjectForm({ id: 3, lab_id: 1, code: "S02", sex: "female", height_m: 1.6, mass_kg: null, birth_year: null,
                         notes: "left knee", created_at: "2026-12-20T10:00:00Z" } as never))
      .toEqual({ code: "S02", sex: "female", height_m: "1.6", mass_kg: "", birth_year: "", notes: "left knee" });
  });

  it("say which number fields hold no number before anything is sent", () => {
    expect(numberFieldErrors({ ...subjectForm(), height_m: "1.72", mass_kg: "seventy" }))
      .toEqual({ mass_kg: "“seventy” is not a number: enter a mass in kilograms, e.g. 70.5" });
  });
});
