/**
 * Issue #30's path without dead ends: the processing dialog with its defaults starts the job; a failed
 * later job (joint angles without the subject's mass) leaves the review reachable and is shown beside it,
 * on the trial page and in the session's list; a second tab of the signed-in session saves the subject.
 */
import { expect, test } from "@playwright/test";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { api, ARTIFACTS, ok, processWithDialog, signIn, state } from "./helpers";

test.describe.configure({ mode: "serial" });

const setup = { trialId: 0, sessionId: 0, subjectId: 0, code: "" };

test.beforeAll(async () => {
  const { users, scene } = state();
  const manager = await api(users.manager);
  const rig = await ok<{ id: number }>(manager.post("/api/v1/rigs", { data: { name: "path ring", cameras: ["cam01", "cam02", "cam03", "cam04"] } }));
  const calibration = await ok<{ id: number }>(manager.post("/api/v1/calibrations", { multipart: {
    rig_id: String(rig.id),
    file: { name: "calibration.toml", mimeType: "application/toml", buffer: readFileSync(join(scene, "calibration.toml")) } } }));
  await ok(manager.post(`/api/v1/calibrations/${calibration.id}/activate`));
  await manager.dispose();
  const clinician = await api(users.clinician);
  setup.code = `T-${Date.now().toString(36)}`;
  const subject = await ok<{ id: number }>(clinician.post("/api/v1/subjects", { data: { code: setup.code, height_m: 1.72 } }));
  const session = await ok<{ id: number }>(clinician.post("/api/v1/sessions", { data: { subject_id: subject.id, date: "2026-12-20" } }));
  const trial = await ok<{ id: number }>(clinician.post("/api/v1/trials", { data: { session_id: session.id, rig_id: rig.id, kind: "dynamic", name: "path walk" } }));
  await ok(clinician.put(`/api/v1/trials/${trial.id}/detections`, {
    headers: { "Content-Type": "application/octet-stream" }, data: readFileSync(join(scene, "detections.npz")) }));
  await clinician.dispose();
  Object.assign(setup, { trialId: trial.id, sessionId: session.id, subjectId: subject.id });
});

test("the dialog's defaults start a job; a failed later job leaves the review reachable, shown beside it", async ({ page }) => {
  const { users, baseURL } = state();
  await signIn(page, users.clinician);
  await page.goto(`${baseURL}/trials/${setup.trialId}`);
  await expect(page.getByTestId("crumbs")).toContainText(`Subject ${setup.code} › Session of 2026-12-20 ›`);
  await page.getByRole("button", { name: "Process the trial…" }).click();
  const dialog = page.getByRole("dialog", { name: "Process the trial" });
  await expect(dialog.getByRole("checkbox", { name: /Anatomical markers/ })).toBeChecked();
  await expect(dialog.getByRole("checkbox", { name: /Joint angles/ })).toBeDisabled();
  await expect(dialog.getByTestId("cannot-run-kinematics")).toContainText("Enter the subject's height and mass to get joint angles.");
  // The dialog's triangulation is the service's default, read from its OpenAPI document (temporal), named so.
  const openapi = await (await page.request.get(`${baseURL}/api/v1/openapi.json`)).json();
  const serviceDefault = openapi.components.schemas.ProcessIn.properties.method.default;
  expect(serviceDefault).toBe("temporal");
  await expect(dialog.getByLabel("Triangulation")).toHaveValue(serviceDefault);
  await expect(dialog.getByLabel("Triangulation").locator("option:checked")).toHaveText(/ \(default\)$/);
  await expect(dialog.getByLabel(/Detector/)).toHaveCount(0); // 2D detections uploaded: no detection to choose
  await page.screenshot({ path: join(ARTIFACTS, "process-dialog-1280x800.png") });
  await dialog.getByRole("button", { name: "Cancel" }).click();
  await expect(dialog).toBeHidden();

  await processWithDialog(page);
  const job = page.getByLabel(/^Job \d+$/);
  await expect(job.getByTestId("job-status")).toHaveText("succeeded", { timeout: 240_000 });
  await expect(page.getByRole("link", { name: "Open the review" })).toBeVisible();
  const markers = await (await page.request.get(`${baseURL}/api/v1/trials/${setup.trialId}/markers`)).json();
  expect(markers.metadata.method).toBe("temporal"); // the dialog left the method to the service
  await expect(job.locator(".stages")).toContainText("3D markers");
  await expect(job.locator(".stages")).not.toContainText(/triangulate|joint_centres|export/);

  // Joint angles asked for through the API while the subject has no mass: that job fails.
  const clinician = await api(users.clinician);
  const failing = await ok<{ id: number }>(clinician.post(`/api/v1/trials/${setup.trialId}/process`, { data: { stages: ["kinematics"] } }));
  await expect.poll(async () => (await ok<{ status: string }>(clinician.get(`/api/v1/jobs/${failing.id}`))).status, { timeout: 240_000 }).toBe("failed");
  await clinician.dispose();
  await page.reload();
  await expect(page.getByTestId("trial-status")).toHaveText("processed");
  await expect(page.getByTestId("trial-failure")).toContainText("Joint angles failed: joint angles need the subject's mass (kg), "
    + "which is not recorded. Enter the subject's mass (kg) on the subject's page, then process the trial again.");
  const failed = page.getByLabel(/^Job \d+$/).getByRole("alert");
  await expect(failed).toContainText("Joint angles failed: Missing or invalid subject measurements");
  await expect(failed).toContainText("Enter the subject's mass (kg) on the subject's page");
  await expect(failed).not.toContainText(/mass_kg|kinematics|Correct the input/);
  await page.screenshot({ path: join(ARTIFACTS, "trial-later-job-failed-1280x800.png"), fullPage: true });
  await page.getByRole("link", { name: "Open the review" }).click();
  await expect(page.getByLabel("Frame", { exact: true })).toBeVisible();
  await expect(page.getByTestId("crumbs")).toContainText(`Subject ${setup.code} › Session of 2026-12-20 › path walk ›`);

  await page.goto(`${baseURL}/sessions/${setup.sessionId}`);
  const row = page.getByRole("row", { name: /path walk/ });
  await expect(row).toContainText("processed");
  await expect(row.getByTestId("trial-failure")).toContainText("Joint angles failed");
  await expect(row.getByRole("link", { name: "Review" })).toBeVisible();
  await page.screenshot({ path: join(ARTIFACTS, "session-trials-1280x800.png"), fullPage: true });
});

test("a second tab of the session saves the subject; joint angles are then on by default", async ({ page, context }) => {
  const { users, baseURL } = state();
  await signIn(page, users.clinician);
  const second = await context.newPage();
  await second.goto(`${baseURL}/subjects/${setup.subjectId}`);
  const form = second.getByRole("form", { name: "Edit subject" });
  await form.getByLabel("Mass (kg)").fill("68.5");
  await form.getByRole("button", { name: "Save" }).click();
  await expect(form.getByRole("status")).toContainText("Saved.");
  await expect(form.getByRole("alert")).toHaveCount(0);
  await second.screenshot({ path: join(ARTIFACTS, "subject-edit-1280x800.png"), fullPage: true });

  await second.goto(`${baseURL}/trials/${setup.trialId}`);
  await second.getByRole("button", { name: "Process again…" }).click();
  const dialog = second.getByRole("dialog", { name: "Process the trial again" });
  await expect(dialog.getByRole("checkbox", { name: /Joint angles/ })).toBeChecked();
  await expect(dialog.getByTestId("cannot-run-kinematics")).toHaveCount(0);
});
