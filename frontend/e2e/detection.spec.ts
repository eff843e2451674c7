/**
 * Detection from video followed on the trial page: the real four-camera pose2sim demo (4 × 100 frames)
 * uploaded as videos, processed by the real worker (MediaPipe), with a bar per camera and the time left
 * while it detects (screenshot in test-artifacts/).
 */
import { expect, test } from "@playwright/test";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { api, ARTIFACTS, ok, processWithDialog, signIn, state } from "./helpers";

const CAMERAS = ["cam_01", "cam_02", "cam_03", "cam_04"];

test("the trial page shows each camera's detection and the time left while the job runs", async ({ page }) => {
  const { users, video } = state();
  const demo = join(dirname(video), "..");
  const manager = await api(users.manager);
  const rig = await ok<{ id: number }>(manager.post("/api/v1/rigs", { data: { name: "pose2sim demo rig", cameras: CAMERAS } }));
  const calibration = await ok<{ id: number }>(manager.post("/api/v1/calibrations", { multipart: {
    rig_id: String(rig.id),
    file: { name: "Calib_qualisys.toml", mimeType: "application/toml", buffer: readFileSync(join(demo, "calibration", "Calib_qualisys.toml")) } } }));
  await ok(manager.post(`/api/v1/calibrations/${calibration.id}/activate`));
  await manager.dispose();
  const clinician = await api(users.clinician);
  const subject = await ok<{ id: number }>(clinician.post("/api/v1/subjects", { data: { code: `D-${Date.now().toString(36)}` } }));
  const session = await ok<{ id: number }>(clinician.post("/api/v1/sessions", { data: { subject_id: subject.id, date: "2026-12-17" } }));
  const trial = await ok<{ id: number }>(clinician.post("/api/v1/trials", { data: { session_id: session.id, rig_id: rig.id, kind: "dynamic", name: "demo videos" } }));
  for (const [i, camera] of CAMERAS.entries()) {
    await ok(clinician.put(`/api/v1/trials/${trial.id}/videos/${camera}`, {
      headers: { "Content-Type": "video/mp4" }, data: readFileSync(join(demo, "videos", `cam0${i + 1}.mp4`)) }));
  }
  await clinician.dispose();

  await signIn(page, users.clinician);
  await page.goto(`${state().baseURL}/trials/${trial.id}`);
  await expect(page.getByTestId("trial-status")).toHaveText("ready");
  await processWithDialog(page);
  const job = page.getByLabel(/^Job \d+$/);
  const cameras = job.getByTestId("camera-progress");
  await expect(cameras).toBeVisible({ timeout: 60_000 });
  for (const camera of CAMERAS) {
    await expect(cameras.getByRole("progressbar", { name: `Detection in ${camera}` })).toBeVisible();
  }
  // Part-way: some camera with some of its 100 frames done, and the worker's estimate of the time left.
  await expect(cameras).toContainText(/\b[1-9]\d? \/ 100 frames/, { timeout: 60_000 });
  await expect(cameras.getByTestId("detection-time-left")).toContainText(/about \d+ (s|min) left/, { timeout: 60_000 });
  await page.screenshot({ path: join(ARTIFACTS, "detection-progress-1280x800.png"), fullPage: true });

  await expect(job.getByTestId("job-status")).toHaveText("succeeded", { timeout: 240_000 });
  await expect(cameras).toHaveCount(0);
  await expect(page.getByTestId("trial-status")).toHaveText("processed");
});
