/**
 * Issue #30's whole path, as a clinician takes it in the browser: the real pose2sim demo's four videos
 * (4 × 100 frames, no static trial) uploaded on a rig whose cameras are named like the videos (cam01…, the
 * calibration's cam_01…), processed with the dialog's defaults by the real worker, then joint angles and the
 * gait summary of the walk. The clinician makes no API call; the lab manager's rig set-up goes through the API
 * (its pages have their own specs).
 */
import { expect, test } from "@playwright/test";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { api, ARTIFACTS, ok, processWithDialog, signIn, state } from "./helpers";

const CAMERAS = ["cam01", "cam02", "cam03", "cam04"];
const RIG = "four videos rig";

test("a clinician uploads four videos, processes with the dialog's defaults and reaches joint angles without a static trial", async ({ page }) => {
  test.setTimeout(600_000);
  const { users, video, baseURL } = state();
  const demo = join(dirname(video), "..");
  const manager = await api(users.manager);
  const rig = await ok<{ id: number }>(manager.post("/api/v1/rigs", { data: { name: RIG, cameras: CAMERAS } }));
  const calibration = await ok<{ id: number }>(manager.post("/api/v1/calibrations", { multipart: {
    rig_id: String(rig.id),
    file: { name: "Calib_qualisys.toml", mimeType: "application/toml", buffer: readFileSync(join(demo, "calibration", "Calib_qualisys.toml")) } } }));
  await ok(manager.post(`/api/v1/calibrations/${calibration.id}/activate`));
  await manager.dispose();

  await signIn(page, users.clinician);
  await page.getByRole("link", { name: "Subjects" }).click();
  const newSubject = page.getByRole("form", { name: "New subject" });
  const code = `V-${Date.now().toString(36)}`;
  await newSubject.getByLabel("Code (pseudonymous)").fill(code);
  await newSubject.getByLabel("Height (m)").fill("1.72");
  await newSubject.getByLabel("Mass (kg)").fill("70");
  await newSubject.getByRole("button", { name: "Create subject" }).click();
  await newSubject.getByRole("status").getByRole("link", { name: code }).click();
  const newSession = page.getByRole("form", { name: "New session" });
  await newSession.getByLabel("Condition").fill("walk, no static trial");
  await newSession.getByRole("button", { name: "Create session" }).click();
  await newSession.getByRole("status").getByRole("link").click();
  const newTrial = page.getByRole("form", { name: "New trial" });
  await newTrial.getByLabel("Name").fill("demo walk");
  await newTrial.getByLabel("Kind").selectOption("dynamic");
  await newTrial.getByLabel("Rig").selectOption({ label: `${RIG} (4 cameras)` });
  await newTrial.getByRole("button", { name: "Create trial" }).click();
  await expect(page.getByRole("heading", { name: "demo walk" })).toBeVisible();
  await expect(page.getByTestId("crumbs")).toContainText(`Subject ${code}`);

  for (const [i, camera] of CAMERAS.entries()) {
    const upload = page.getByTestId(`upload-video-${camera}`);
    await upload.locator("input[type=file]").setInputFiles(join(demo, "videos", `cam0${i + 1}.mp4`));
    await expect(upload).toContainText("stored", { timeout: 60_000 });
  }
  await processWithDialog(page, async (dialog) => {
    await expect(dialog.getByRole("checkbox", { name: /Joint angles/ })).toBeChecked();
    await page.screenshot({ path: join(ARTIFACTS, "four-videos-dialog-1280x800.png") });
  });
  const job = page.getByLabel(/^Job \d+$/);
  await expect(job.getByTestId("job-status")).toHaveText("succeeded", { timeout: 480_000 });
  await expect(page.getByTestId("trial-status")).toHaveText("processed");

  await page.getByRole("link", { name: "Open the review" }).click();
  await page.getByRole("link", { name: /Joint kinematics/ }).click();
  await expect(page.getByRole("heading", { name: /Joint kinematics/ })).toBeVisible();
  await expect(page.getByRole("alert")).toHaveCount(0);
  await expect(page.getByText(/scaled from the dynamic trial/)).toBeVisible();
  await expect(page.getByText(/expected error of this scaling against a static trial: \d+\.\d° mean RMSE/)).toBeVisible();
  await expect(page.getByRole("img", { name: "Joint angles over time" })).toBeVisible();
  const coordinates = page.getByRole("table", { name: "Coordinates" });
  await expect(coordinates.getByRole("row", { name: /knee angle \(right\)/ })).toContainText(/-?\d+\.\d/);
  // The demo's 100 frames hold one right heel strike: no complete cycle, said in a sentence instead of empty charts.
  await expect(page.getByTestId("no-cycle")).toContainText("No complete gait cycle in this trial");
  await expect(page.getByRole("img", { name: /over the gait cycle/ })).toHaveCount(0);
  await expect(page.getByRole("table", { name: "Spatiotemporal parameters" })).toBeVisible();
  await page.waitForTimeout(500);
  await page.screenshot({ path: join(ARTIFACTS, "four-videos-kinematics-1280x800.png"), fullPage: true });
  await page.setViewportSize({ width: 1920, height: 1080 });
  await page.screenshot({ path: join(ARTIFACTS, "four-videos-kinematics-1920x1080.png"), fullPage: true });
  expect(page.url()).toContain(baseURL);
});
