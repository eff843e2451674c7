/**
 * The main flows in the browser against the real service: a lab manager sets up a rig and activates its
 * calibration; a clinician creates a subject and a session, uploads a trial's detections and ground truth,
 * watches it process, reviews it (scrubbing frames, selecting a marker) and downloads a TRC; bad input,
 * a dropped connection during a video upload and a trial that cannot be processed yet are shown, not lost.
 */
import { expect, test, type Page } from "@playwright/test";
import { readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { ARTIFACTS, api, ok, processWithDialog, signIn, state } from "./helpers";

test.describe.configure({ mode: "serial" });

const RIG = "e2e ring of 4";

test("a lab manager creates a rig, uploads its calibration and activates it", async ({ page }) => {
  const { users, scene } = state();
  await signIn(page, users.manager);
  await page.getByRole("link", { name: "Rigs & calibrations" }).click();
  const newRig = page.getByRole("form", { name: "New rig" });
  await newRig.getByLabel("Name").fill("");
  await newRig.getByRole("button", { name: "Create rig" }).click();
  await expect(newRig.getByRole("alert").first()).toContainText(/Name cannot be empty/);
  await newRig.getByLabel("Name").fill(RIG);
  await newRig.getByLabel(/Cameras/).fill("cam01, cam02, cam03, cam04");
  await newRig.getByRole("button", { name: "Create rig" }).click();
  const rig = page.getByRole("article", { name: `Rig ${RIG}` });
  await expect(rig).toContainText("cam01, cam02, cam03, cam04");

  const corrupt = join(ARTIFACTS, "corrupt-calibration.toml");
  writeFileSync(corrupt, "[cam01]\nname = 'cam01'\nsize = [1920\n");
  await rig.getByLabel(/Upload a calibration/).setInputFiles(corrupt);
  await expect(rig.getByRole("alert")).toContainText("Calibration failed");
  const huge = join(ARTIFACTS, "too-large-calibration.toml");
  writeFileSync(huge, `# ${"x".repeat(2 << 20)}\n`);
  await rig.getByLabel(/Upload a calibration/).setInputFiles(huge);
  await expect(rig.getByRole("alert")).toContainText("at most");
  await expect(rig.getByRole("alert")).toContainText("Choose a smaller file");
  await rig.getByLabel(/Upload a calibration/).setInputFiles(join(scene, "calibration.toml"));
  const activate = rig.getByRole("button", { name: /Activate #/ });
  await expect(activate).toBeVisible();
  await activate.click();
  await expect(rig.getByText("active", { exact: true })).toBeVisible();
  await rig.getByRole("link", { name: /^#\d+$/ }).first().click();
  await expect(page.getByRole("heading", { name: /Calibration #\d+ active/ })).toBeVisible();
  await expect(page.getByRole("cell", { name: "cam04" })).toBeVisible();
});

async function createSubjectAndSession(page: Page): Promise<string> {
  await page.getByRole("link", { name: "Subjects" }).click();
  const form = page.getByRole("form", { name: "New subject" });
  const code = `P-${Date.now().toString(36)}`;
  await form.getByLabel("Code (pseudonymous)").fill(code);
  await form.getByLabel("Height (m)").fill("17.2");
  await form.getByRole("button", { name: "Create subject" }).click();
  await expect(form.locator(".field", { hasText: "Height (m)" }).getByRole("alert")).toContainText(/less than|3/);
  await form.getByLabel("Height (m)").fill("1.72");
  await form.getByRole("button", { name: "Create subject" }).click();
  await form.getByRole("status").getByRole("link", { name: code }).click();
  await expect(page.getByRole("heading", { name: `Subject ${code}` })).toBeVisible();
  const session = page.getByRole("form", { name: "New session" });
  await session.getByLabel("Condition").fill("barefoot walk");
  await session.getByRole("button", { name: "Create session" }).click();
  await session.getByRole("status").getByRole("link").click();
  await expect(page.getByRole("heading", { name: /Session of .* barefoot walk/ })).toBeVisible();
  return page.url();
}

async function createTrial(page: Page, name: string, kind: string): Promise<void> {
  const form = page.getByRole("form", { name: "New trial" });
  await form.getByLabel("Name").fill(name);
  await form.getByLabel("Kind").selectOption(kind);
  await form.getByLabel("Rig").selectOption({ label: `${RIG} (4 cameras)` });
  await form.getByRole("button", { name: "Create trial" }).click();
  await expect(page.getByRole("heading", { name })).toBeVisible();
}

let sessionUrl = "";

test("a clinician uploads a trial, watches it process, reviews it and downloads a TRC", async ({ page }) => {
  const { users, scene } = state();
  await signIn(page, users.clinician);
  sessionUrl = await createSubjectAndSession(page);
  await createTrial(page, "walk 1", "validation");

  const detections = page.getByTestId("upload-detections-2D-detections---npz-");
  await detections.locator("input[type=file]").setInputFiles(join(scene, "ground_truth.trc"));
  await expect(detections.getByRole("alert")).toContainText("not 2D detections");
  await detections.locator("input[type=file]").setInputFiles(join(scene, "detections.npz"));
  await expect(detections).toContainText("100 %");
  await expect(detections).toContainText("stored");
  await page.getByLabel(/Ground truth/).setInputFiles(join(scene, "ground_truth.trc"));
  await expect(page.locator(".upload", { hasText: "Ground truth" })).toContainText("stored");

  await processWithDialog(page);
  const job = page.getByLabel(/^Job \d+$/);
  await expect(job).toBeVisible();
  await expect(job.getByRole("progressbar", { name: "Overall progress" })).toBeVisible();
  await expect(job.getByTestId("job-status")).toHaveText("succeeded", { timeout: 240_000 });
  await expect(page.getByTestId("trial-status")).toHaveText("processed");

  await page.getByRole("link", { name: "Open the review" }).click();
  const frame = page.getByLabel("Frame", { exact: true });
  await expect(frame).toBeVisible();
  await expect(page.locator("iframe.viewer")).toBeVisible();
  await frame.focus();
  for (let i = 0; i < 5; i++) await page.keyboard.press("ArrowRight");
  await expect(page.getByTestId("frame-readout")).toContainText("5 / 178");
  await expect(page).toHaveURL(/frame=5/);
  await frame.fill("120");
  await expect(page).toHaveURL(/frame=120/);
  const rasis = page.getByRole("checkbox", { name: "RASIS" });
  await rasis.click();
  await expect(page).toHaveURL(/markers=RASIS/);
  await expect(rasis).toBeChecked();
  await expect(page.getByRole("img", { name: "RASIS position over time" })).toBeVisible();
  await expect(page.getByRole("img", { name: /Rays per point/ })).toBeVisible();
  await expect(page.getByRole("img", { name: "Accuracy profile" })).toBeVisible();
  await expect(page.getByRole("table", { name: "Per-marker errors" })).toContainText("RASIS");
  const overlay = page.getByTestId("overlay-canvas");
  await expect(overlay).toHaveAttribute("data-points", /^[1-9]\d*$/);
  await page.getByLabel("Camera").selectOption("cam03");
  await expect(page).toHaveURL(/camera=cam03/);
  await page.waitForTimeout(4000); // the 3D view draws in software WebGL
  await page.screenshot({ path: join(ARTIFACTS, "review-1280x800.png"), fullPage: true });
  await page.setViewportSize({ width: 800, height: 1280 });
  await page.screenshot({ path: join(ARTIFACTS, "review-tablet-800x1280.png"), fullPage: true });
  await page.setViewportSize({ width: 1280, height: 800 });

  const link = page.url();
  await page.reload();
  await expect(page.getByTestId("frame-readout")).toContainText("120 / 178");
  expect(page.url()).toBe(link);

  const download = page.waitForEvent("download");
  await page.getByRole("link", { name: "Markers TRC" }).click();
  const trc = readFileSync(await (await download).path(), "utf8");
  expect(trc.split("\n")[0]).toMatch(/PathFileType/);
  expect(trc).toContain("RASIS");
  expect(trc.split("\n").length).toBeGreaterThan(179);
  await expect(page.getByTestId("result-jobs")).toHaveCount(0);

  // A later job that triangulates with all cameras and only exports: the review shows its markers and says
  // that the report and its plots describe the earlier job's.
  const trialId = Number(/\/trials\/(\d+)\/review/.exec(page.url())![1]);
  const client = await api(users.clinician);
  const later = await ok<{ id: number }>(client.post(`/api/v1/trials/${trialId}/process`,
    { data: { stages: ["export"], method: "weighted", export_formats: ["trc"] } }));
  await expect.poll(async () => (await ok<{ status: string }>(client.get(`/api/v1/jobs/${later.id}`))).status,
    { timeout: 120_000 }).toBe("succeeded");
  await client.dispose();
  await page.reload();
  const sources = page.getByTestId("result-jobs");
  await expect(sources).toContainText(`the markers from job ${later.id}`);
  await expect(sources).toContainText(/the joint centres, report and its plots from job \d+/);
});

test("a dropped connection during a video upload resumes; bad files and a job that cannot run are explained", async ({ page }) => {
  const { users, video, fitVideo } = state();
  await signIn(page, users.clinician);
  await page.goto(sessionUrl);
  await createTrial(page, "video only", "dynamic");
  const cam01 = page.getByTestId("upload-video-cam01");
  await cam01.locator("input[type=file]").setInputFiles({ name: "notes.txt", mimeType: "text/plain", buffer: Buffer.from("hello") });
  await expect(cam01.getByRole("alert")).toContainText("not a video");

  let dropped = 0;
  await page.route("**/videos/cam01/uploads/*", async (route) => {
    if (route.request().method() === "PATCH" && dropped === 0) {
      dropped += 1;
      await route.abort("connectionreset");
      return;
    }
    await route.continue();
  });
  await cam01.locator("input[type=file]").setInputFiles(fitVideo);
  await expect(cam01.getByRole("status")).toContainText("resuming");
  await expect(cam01).toContainText("stored", { timeout: 60_000 });
  expect(dropped).toBe(1);

  // A real portrait video for a camera calibrated at 1920×1200: probed when its upload completes and
  // refused at once, naming the camera (not the storage file); the trial is not ready with one video of four.
  const cam02 = page.getByTestId("upload-video-cam02");
  await cam02.locator("input[type=file]").setInputFiles(video);
  await expect(cam02.getByRole("alert")).toContainText("calibrated at 1920×1200", { timeout: 60_000 });
  await expect(cam02.getByRole("alert")).toContainText("the video of camera cam02");
  await expect(cam02.getByRole("alert")).toContainText("Problem type: invalid-video");
  await expect(page.getByTestId("trial-status")).toHaveText("created");
  // A partial upload (1 video of 4) cannot be processed, and the page names the cameras still missing.
  await expect(page.getByRole("button", { name: "Process the trial…" })).toBeDisabled();
  await expect(page.getByTestId("missing-inputs")).toContainText("Still missing the videos of cam02, cam03 and cam04 (1 of 4 uploaded)");
  await page.screenshot({ path: join(ARTIFACTS, "trial-partial-upload-1280x800.png"), fullPage: true });

  await createTrialAndProcessWithoutInputs(page);
});

async function createTrialAndProcessWithoutInputs(page: Page) {
  await page.goto(sessionUrl);
  await createTrial(page, "empty", "dynamic");
  await expect(page.getByRole("button", { name: "Process the trial…" })).toBeDisabled();
  await expect(page.getByTestId("missing-inputs")).toHaveText("Upload one video per camera, or the 2D detections, to process the trial.");
  await expect(page.getByRole("heading", { name: "empty" })).toBeVisible();
}

test("sign-in and the trial list work from the keyboard alone", async ({ page }) => {
  const { baseURL, users, password } = state();
  await page.goto(`${baseURL}/sign-in`);
  await page.keyboard.type(users.clinician);
  await page.keyboard.press("Tab");
  await page.keyboard.type(password);
  await page.keyboard.press("Enter");
  await expect(page.getByRole("button", { name: "Sign out" })).toBeVisible();
  await page.goto(sessionUrl);
  const link = page.getByRole("link", { name: "walk 1" });
  await link.focus();
  await page.keyboard.press("Enter");
  await expect(page.getByRole("heading", { name: /walk 1/ })).toBeVisible();
  await page.getByRole("link", { name: "Open the review" }).focus();
  await page.keyboard.press("Enter");
  await page.getByLabel("Frame", { exact: true }).focus();
  await page.keyboard.press("End");
  await expect(page.getByTestId("frame-readout")).toContainText("178 / 178");
});
