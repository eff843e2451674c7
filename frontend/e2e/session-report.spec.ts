/**
 * Issue 33's pages against the real service: a subject with two visits (each a static and walking trials,
 * processed with joint angles by the real worker) and a third not processed yet. The session report (gait
 * parameters, the curves, data quality, a walk left out and put back), the PDF download, the compare picker
 * (the differences against the minimal detectable change), a lab manager's reference group, a session that
 * says what to process first, and the subject's sessions over time. Screenshots at 1280×800 and 1920×1080 in
 * test-artifacts/. The visits' walks are SIMULATED from the real recording rris-walking.tsv with different
 * seeds of the detector's corruption (so the numbers of the two visits differ a little, as repeated walks do).
 */
import { expect, test, type APIRequestContext, type Page } from "@playwright/test";
import { execFileSync } from "node:child_process";
import { readFileSync, statSync } from "node:fs";
import { join } from "node:path";
import { REPO } from "./global-setup";
import { api, ARTIFACTS, ok, rigWithCalibration, signIn, state } from "./helpers";

test.describe.configure({ mode: "serial" });

const RIG = "report ring of 4";

interface Setup { subjectId: number; subjectCode: string; before: number; after: number; afterWalks: number[]; pending: number }
let setup: Setup;

/** The scene's 2D detections with the detector's corruption drawn from `seed` (the same cameras and calibration). */
function detectionsOf(seed: number): Buffer {
  const { scene, work } = state();
  if (seed === 0) return readFileSync(join(scene, "detections.npz"));
  const folder = join(work, `report-scene-${seed}`);
  const shared = process.env.ANATOMOCAP_SHARED_DATA ?? join(REPO, "..", "shared", "data");
  execFileSync(join(REPO, ".venv", "bin", "anatomocap"),
               ["simulate", join(shared, "mocap", "rris-walking.tsv"), "-o", folder, "--cameras", "4", "--seed", String(seed)]);
  return readFileSync(join(folder, "detections.npz"));
}

test.beforeAll(async () => {
  test.setTimeout(420_000);
  const { users, scene } = state();
  const manager = await api(users.manager);
  const rigId = await rigWithCalibration(manager, RIG, join(scene, "calibration.toml"));
  await manager.dispose();

  const clinician = await api(users.clinician);
  const code = `G-${Date.now().toString(36)}`;
  const subject = await ok<{ id: number }>(clinician.post("/api/v1/subjects", { data: { code, height_m: 1.72, mass_kg: 70, birth_year: 1980 } }));
  const session = async (date: string, condition: string) =>
    (await ok<{ id: number }>(clinician.post("/api/v1/sessions", { data: { subject_id: subject.id, date, condition } }))).id;
  const trial = async (sessionId: number, kind: string, name: string, detections: Buffer) => {
    const made = await ok<{ id: number }>(clinician.post("/api/v1/trials", { data: { session_id: sessionId, rig_id: rigId, kind, name } }));
    await ok(clinician.put(`/api/v1/trials/${made.id}/detections`, { headers: { "Content-Type": "application/octet-stream" }, data: detections }));
    return made.id;
  };
  const [seed0, seed1, seed2] = [detectionsOf(0), detectionsOf(1), detectionsOf(2)];
  const before = await session("2026-06-01", "before surgery");
  const after = await session("2026-12-20", "after surgery");
  const pending = await session("2026-12-22", "follow-up");
  // The static trials give the kinematics stage its static pose (the same SIMULATED scene, triangulated).
  const jobs: [number, string[]][] = [
    [await trial(before, "static", "static pose", seed0), ["triangulate"]],
    [await trial(after, "static", "static pose", seed0), ["triangulate"]],
    [await trial(before, "dynamic", "walk", seed1), ["kinematics"]],
    [await trial(after, "dynamic", "walk 1", seed0), ["kinematics"]],
    [await trial(after, "dynamic", "walk 2", seed2), ["kinematics"]],
  ];
  const afterWalks = [jobs[3][0], jobs[4][0]];
  await trial(pending, "dynamic", "follow-up walk", seed0);
  await waitForJobs(clinician, jobs);
  await clinician.dispose();
  setup = { subjectId: subject.id, subjectCode: code, before, after, afterWalks, pending };
});

/** Starts each trial's job (in order: the static trials first) and waits until every one has succeeded. */
async function waitForJobs(client: APIRequestContext, jobs: [number, string[]][]): Promise<void> {
  const ids: number[] = [];
  for (const [trialId, stages] of jobs) ids.push((await ok<{ id: number }>(client.post(`/api/v1/trials/${trialId}/process`, { data: { stages } }))).id);
  for (const id of ids) {
    await expect.poll(async () => (await ok<{ status: string }>(client.get(`/api/v1/jobs/${id}`))).status, { timeout: 360_000 }).toBe("succeeded");
  }
}

const sessionUrl = (id: number, query = "") => `${state().baseURL}/sessions/${id}${query}`;

async function shoot(page: Page, name: string) {
  for (const [width, height] of [[1280, 800], [1920, 1080]]) {
    await page.setViewportSize({ width, height });
    await page.waitForTimeout(800);
    await page.mouse.move(0, 0);
    await page.screenshot({ path: join(ARTIFACTS, `${name}-${width}x${height}.png`), fullPage: true });
  }
  await page.setViewportSize({ width: 1280, height: 800 });
}

/** Downloads the report's PDF from its link and checks the file and the service's answer for it. */
async function downloadPdf(page: Page, expectedQuery: string): Promise<void> {
  const link = page.getByRole("link", { name: "Download PDF" });
  const href = await link.getAttribute("href");
  expect(href).toMatch(new RegExp(`/report\\.pdf${expectedQuery.replace("?", "\\?")}$`));
  const [download] = await Promise.all([page.waitForEvent("download"), link.click()]);
  const path = await download.path();
  const bytes = readFileSync(path);
  expect(bytes.subarray(0, 5).toString("latin1")).toBe("%PDF-");
  expect(statSync(path).size).toBeGreaterThan(20_000);
  expect(download.suggestedFilename()).toMatch(/^session-\d+-report\.pdf$/);
  const answer = await page.request.get(`${state().baseURL}${href}`);
  expect(answer.status()).toBe(200);
  expect(answer.headers()["content-type"]).toBe("application/pdf");
}

test("the session report: parameters per side, curves in three planes, data quality, a walk left out and put back, the PDF", async ({ page }) => {
  await signIn(page, state().users.clinician);
  await page.goto(sessionUrl(setup.after));
  const report = page.getByRole("region", { name: "Gait report" });
  await expect(report.getByRole("heading", { name: "Gait report" })).toBeVisible();
  await expect(report.getByTestId("report-subject")).toContainText(`Subject ${setup.subjectCode} · 46 years · 1.72 m · 70.0 kg · session of 2026-12-20 · after surgery`);
  const parameters = report.getByRole("table", { name: "Gait parameters" });
  const cadence = parameters.getByRole("row", { name: /^Cadence \(steps\/min\)/ });
  await expect(cadence).toContainText(/\d+\.\d ± \d+\.\d \(n = \d+\)/);
  await expect(parameters.getByRole("row", { name: /^Walking speed \(m\/s\)/ })).toContainText(/\d\.\d\d ± \d\.\d\d/);
  await expect(parameters.getByRole("row", { name: /^Stance \(% of the gait cycle\)/ })).toContainText(/[+−]?\d+\.\d %|—/);
  for (const title of ["Pelvic tilt, sagittal plane", "Pelvic obliquity, frontal plane", "Pelvic rotation, transverse plane", "Hip flexion, sagittal plane",
                       "Hip adduction, frontal plane", "Hip rotation, transverse plane", "Knee flexion, sagittal plane", "Ankle dorsiflexion, sagittal plane"]) {
    await expect(report.getByRole("img", { name: `${title} over the gait cycle` })).toBeVisible();
  }
  await expect(report.getByTestId("reference-group")).toContainText("No reference group yet");
  await expect(report.getByRole("button", { name: /reference group/ })).toHaveCount(0);
  const quality = report.getByRole("table", { name: "Data quality" });
  await expect(quality.locator("tbody tr")).toHaveCount(2);
  await expect(quality.getByRole("row", { name: /^walk 1/ })).toContainText(/\d+\.\d \/ \d+\.\d.*imported \.toml/);
  await expect(report).not.toContainText(/NaN|undefined|null/);

  // Walk 2 left out: its cycles leave the figures (the cadence's n falls), the row says so; then put back.
  const trials = report.getByRole("table", { name: "Trials of the report" });
  const walk2 = trials.getByRole("row", { name: /^walk 2/ });
  await expect(walk2).toContainText("used");
  const nOf = async () => Number((await cadence.textContent())!.match(/n = (\d+)/)![1]);
  const together = await nOf();
  await walk2.getByRole("button", { name: "Leave out" }).click();
  await expect(walk2).toContainText("left out");
  await expect.poll(nOf).toBeLessThan(together);
  await expect(quality.locator("tbody tr")).toHaveCount(1);
  // The last walk used cannot be left out.
  await expect(trials.getByRole("row", { name: /^walk 1/ }).getByRole("button", { name: "Leave out" })).toBeDisabled();
  await page.reload();
  await expect(walk2).toContainText("left out");
  await walk2.getByRole("button", { name: "Put back" }).click();
  await expect(walk2).toContainText("used");
  await expect.poll(nOf).toBe(together);
  await shoot(page, "session-report");
  await downloadPdf(page, "");
});

test("compare with the earlier visit: curves overlaid, differences against the minimal detectable change, the compared PDF", async ({ page }) => {
  await signIn(page, state().users.clinician);
  await page.goto(sessionUrl(setup.after));
  const picker = page.getByLabel("Compare with…");
  await expect(picker.locator("option")).toHaveText(["none: this session alone", "2026-12-22 — follow-up", "2026-06-01 — before surgery"]);
  await picker.selectOption({ label: "2026-06-01 — before surgery" });
  await expect(page).toHaveURL(new RegExp(`compare=${setup.before}`));
  const differences = page.getByRole("table", { name: "Differences between the sessions" });
  await expect(differences.getByRole("caption")).toHaveText("Change since the session of 2026-06-01 (before surgery): this session minus that one");
  const speed = differences.getByRole("row", { name: /^Walking speed \(m\/s\) right/ });
  await expect(speed).toContainText(/[+−]?\d\.\d\d/);
  await expect(speed).toContainText(/beyond the MDC|within the MDC|no minimal detectable change/);
  await expect(page.getByTestId("mdc-note")).not.toBeEmpty();
  await expect(page.getByTestId("reference-group")).toContainText("dashed: the session of 2026-06-01 (before surgery)");
  await shoot(page, "session-report-compared");
  await downloadPdf(page, `?compare_to=${setup.before}`);
  // A session without a report cannot be compared with: the page says so and offers to choose another.
  await picker.selectOption({ label: "2026-12-22 — follow-up" });
  await expect(page.getByTestId("compare-not-ready")).toContainText("The session of 2026-12-22 — follow-up has no gait report yet to compare with");
});

test("a lab manager adds a session to the reference group; the band names the group's size; taken out again", async ({ page }) => {
  await signIn(page, state().users.manager);
  await page.goto(sessionUrl(setup.before));
  await expect(page.getByTestId("reference-membership")).toHaveText("This session is not one of the lab’s reference group.");
  await page.getByRole("button", { name: "Add this session to the lab’s reference group" }).click();
  await expect(page.getByTestId("reference-membership")).toContainText("This session is one of the lab’s reference group");
  await expect(page.getByTestId("reference-group")).toContainText(/reference band, mean ± 1 SD of its reference group \(1 session of 1 subject, \d+ cycles, this session among them\)/);
  await page.goto(sessionUrl(setup.after));
  await expect(page.getByTestId("reference-group")).toContainText(/\(1 session of 1 subject, \d+ cycles\)/);
  await shoot(page, "session-report-reference-band");
  await page.goto(sessionUrl(setup.before));
  await page.getByRole("button", { name: "Take this session out of the reference group" }).click();
  await expect(page.getByTestId("reference-membership")).toHaveText("This session is not one of the lab’s reference group.");
  await expect(page.getByTestId("reference-group")).toContainText("No reference group yet");
});

test("a session without joint angles says what to process first, one whose walks are all left out offers them back; the subject page shows the sessions over time", async ({ page }) => {
  await signIn(page, state().users.clinician);
  await page.goto(sessionUrl(setup.pending));
  const notReady = page.getByTestId("report-not-ready");
  await expect(notReady).toContainText("No gait report yet. The report needs a walk with joint angles: process “follow-up walk” first, with “Joint angles” ticked");
  await expect(page.getByRole("link", { name: "Download PDF" })).toHaveCount(0);
  await shoot(page, "session-report-not-ready");

  // Every walk left out (another client may do it; the page keeps the last one): the page offers them back.
  const clinician = await api(state().users.clinician);
  await ok(clinician.put(`/api/v1/sessions/${setup.after}/report/left-out`, { data: { trial_ids: setup.afterWalks } }));
  await clinician.dispose();
  await page.goto(sessionUrl(setup.after));
  await expect(page.getByTestId("report-not-ready")).toContainText("either this session’s walks are all left out of the report");
  await page.getByRole("button", { name: "Put every walk back into the report" }).click();
  await expect(page.getByRole("table", { name: "Gait parameters" })).toBeVisible();
  await expect(page.getByRole("table", { name: "Trials of the report" }).getByRole("row", { name: /^walk 2/ })).toContainText("used");

  await page.goto(`${state().baseURL}/subjects/${setup.subjectId}`);
  const trend = page.getByRole("region", { name: "Sessions over time" });
  for (const title of ["Walking speed (m/s)", "Cadence (steps/min)", "Knee range of motion (°)"]) {
    await expect(trend.getByRole("img", { name: `${title} over the sessions` })).toBeVisible();
  }
  const rows = trend.getByRole("table", { name: "Sessions over time" }).locator("tbody tr");
  await expect(rows).toHaveCount(3);
  await expect(rows.nth(0)).toContainText(/^2026-06-01 — before surgery\d\.\d\d \/ \d\.\d\d/);
  await expect(rows.nth(2)).toContainText("no gait report yet");
  await shoot(page, "subject-trend");
});
