/**
 * Issue 30's screenshot pass: every page at 1280×800 and 1920×1080 as a clinician, a lab manager and an
 * admin (test-artifacts/pages/<role>-<page>-<size>.png, to be looked at), with no error in the console of
 * the page or of its 3D view; and the review played to its end without a WebGL error.
 */
import { expect, test, type ConsoleMessage, type Page } from "@playwright/test";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { api, ARTIFACTS, ok, signIn, state } from "./helpers";

const SIZES = [[1280, 800], [1920, 1080]] as const;
const setup = { subjectId: 0, sessionId: 0, trialId: 0, calibrationId: 0 };

test.beforeAll(async () => {
  const { users, scene } = state();
  const manager = await api(users.manager);
  const rig = await ok<{ id: number }>(manager.post("/api/v1/rigs", { data: { name: `pages ring ${Date.now().toString(36)}`, cameras: [] } }));
  const calibration = await ok<{ id: number }>(manager.post("/api/v1/calibrations", { multipart: {
    rig_id: String(rig.id), file: { name: "calibration.toml", mimeType: "application/toml", buffer: readFileSync(join(scene, "calibration.toml")) } } }));
  await ok(manager.post(`/api/v1/calibrations/${calibration.id}/activate`));
  await manager.dispose();
  const clinician = await api(users.clinician);
  const subject = await ok<{ id: number }>(clinician.post("/api/v1/subjects", { data: { code: `P-${Date.now().toString(36)}`, height_m: 1.72, mass_kg: 70 } }));
  const session = await ok<{ id: number }>(clinician.post("/api/v1/sessions", { data: { subject_id: subject.id, date: "2026-12-21", condition: "barefoot" } }));
  const trial = await ok<{ id: number }>(clinician.post("/api/v1/trials", { data: { session_id: session.id, rig_id: rig.id, kind: "dynamic", name: "pages walk" } }));
  await ok(clinician.put(`/api/v1/trials/${trial.id}/detections`, { headers: { "Content-Type": "application/octet-stream" }, data: readFileSync(join(scene, "detections.npz")) }));
  const job = await ok<{ id: number }>(clinician.post(`/api/v1/trials/${trial.id}/process`, { data: { method: "strategic" } }));
  await expect.poll(async () => (await ok<{ status: string }>(clinician.get(`/api/v1/jobs/${job.id}`))).status, { timeout: 240_000 }).toBe("succeeded");
  await clinician.dispose();
  Object.assign(setup, { subjectId: subject.id, sessionId: session.id, trialId: trial.id, calibrationId: calibration.id });
});

/**
 * What went wrong while the page was open: console errors, WebGL errors among the warnings (a software GL's
 * performance notes left out), uncaught exceptions, in the page and in its frames (the 3D view's), and the
 * answers of 400 or more by method and path ("GET 404 /api/v1/…").
 */
function watch(page: Page): { problems: string[]; failed: string[] } {
  const seen = { problems: [] as string[], failed: [] as string[] };
  page.on("console", (message: ConsoleMessage) => {
    const text = message.text();
    if ((message.type() === "error" && !text.startsWith("Failed to load resource")) || /GL_INVALID|INVALID_OPERATION/.test(text)) {
      seen.problems.push(`${message.type()}: ${text}`);
    }
  });
  page.on("pageerror", (error) => seen.problems.push(`pageerror: ${error.message}`));
  page.on("response", (response) => {
    if (response.status() >= 400) seen.failed.push(`${response.request().method()} ${response.status()} ${new URL(response.url()).pathname}`);
  });
  return seen;
}

async function shootAll(page: Page, role: string, name: string) {
  for (const [width, height] of SIZES) {
    await page.setViewportSize({ width, height });
    // The 3D view fades its scene in as it draws in software WebGL: seconds on a loaded machine.
    await page.waitForTimeout(name.startsWith("review") ? 8000 : 600);
    await page.mouse.move(0, 0);
    await page.screenshot({ path: join(ARTIFACTS, "pages", `${role}-${name}-${width}x${height}.png`), fullPage: true });
  }
}

for (const role of ["clinician", "manager", "admin"] as const) {
  test(`every page as the ${role}, at 1280×800 and 1920×1080`, async ({ page }) => {
    const { users, baseURL } = state();
    const seen = watch(page);
    await page.goto(`${baseURL}/sign-in`);
    await shootAll(page, role, "sign-in");
    await signIn(page, users[role]);
    const pages: [string, string][] = [
      ["subjects", "/subjects"], ["subject", `/subjects/${setup.subjectId}`], ["session", `/sessions/${setup.sessionId}`],
      ["trial", `/trials/${setup.trialId}`], ["review", `/trials/${setup.trialId}/review?markers=RASIS,LASIS,RPSIS,LPSIS&frame=60`],
      ["kinematics", `/trials/${setup.trialId}/kinematics`], ["rigs", "/rigs"], ["calibration", `/calibrations/${setup.calibrationId}`],
      ["admin", "/admin"],
    ];
    // The main navigation's item of each page stays highlighted on the pages under it: sessions and trials
    // belong to a subject, a calibration to a rig (a clinician has no rigs item: none highlighted there).
    const manager = role !== "clinician";
    const item: Record<string, string | null> = {
      subjects: "Subjects", subject: "Subjects", session: "Subjects", trial: "Subjects", review: "Subjects", kinematics: "Subjects",
      rigs: manager ? "Rigs & calibrations" : null, calibration: manager ? "Rigs & calibrations" : null, admin: manager ? "Admin" : "My API tokens",
    };
    const highlighted = page.getByRole("navigation", { name: "Main" }).locator("a.active");
    for (const [name, path] of pages) {
      await page.setViewportSize({ width: 1280, height: 800 });
      await page.goto(`${baseURL}${path}`);
      await expect(page.locator("main h1, main [role=alert]").first()).toBeVisible();
      await (item[name] === null ? expect(highlighted).toHaveCount(0) : expect(highlighted).toHaveText([item[name]!]));
      await shootAll(page, role, name);
    }
    expect(seen.problems).toEqual([]);
    // The refusals expected, each a page that says what to do: the kinematics of a trial processed without
    // them, and the report of a session without a processed walk (409 report-not-ready).
    const expected = [/^GET 404 \/api\/v1\/trials\/\d+\/kinematics/, /^GET 409 \/api\/v1\/sessions\/\d+\/report$/];
    expect(seen.failed.filter((f) => !expected.some((pattern) => pattern.test(f)))).toEqual([]);
  });
}

test("the review played to its end draws without a WebGL error", async ({ page }) => {
  const { users, baseURL } = state();
  const seen = watch(page);
  await signIn(page, users.clinician);
  await page.goto(`${baseURL}/trials/${setup.trialId}/review?markers=RASIS,LASIS,RPSIS,LPSIS&frame=150`);
  await expect(page.getByTestId("frame-readout")).toContainText("150 /");
  await page.waitForTimeout(3000); // the 3D view opens and draws in software WebGL
  await page.getByRole("button", { name: "Play" }).click();
  await expect(page.getByRole("button", { name: "Play" })).toBeVisible({ timeout: 30_000 });
  await page.waitForTimeout(8000); // the last frame drawn, the scene faded in (see shootAll)
  await page.screenshot({ path: join(ARTIFACTS, "pages", "review-played-to-the-end-1280x800.png") });
  expect(seen.problems).toEqual([]);
});
