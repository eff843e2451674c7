import { describe, expect, it } from "vitest";
import { nextPage } from "./SignInPage";

describe("nextPage", () => {
  it("opens the page that sent here, from the router's state or the link's ?next=", () => {
    expect(nextPage("/trials/3/review?frame=40", "")).toBe("/trials/3/review?frame=40");
    expect(nextPage(undefined, "?next=%2Ftrials%2F3")).toBe("/trials/3");
  });

  it("goes to the subjects for anything that is not a page of this app", () => {
    expect(nextPage(undefined, "")).toBe("/subjects");
    expect(nextPage(undefined, "?next=https%3A%2F%2Fevil.example")).toBe("/subjects");
    expect(nextPage(undefined, "?next=%2F%2Fevil.example")).toBe("/subjects");
    expect(nextPage("/sign-in", "")).toBe("/subjects");
  });
});
