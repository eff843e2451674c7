/**
 * Issue #32 in the browser: a rig whose cameras are not triggered together; its trial's detections come from
 * cameras started at sub-frame offsets (SIMULATED from the e2e scene's recording with the service's own code).
 * The default processing finds the offsets and the trial page says so in words; a lab manager re-processes with
 * offsets of their own from the dialog's advanced part; the review page has the line.
 */
import { expect, test } from "@playwright/test";
import { execFileSync } from "node:child_process";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { api, ARTIFACTS, ok, processWithDialog, PYTHON, signIn, state } from "./helpers";

test.describe.configure({ mode: "serial" });

const setup = { trialId: 0 };
const SHARED = process.env.ANATOMOCAP_SHARED_DATA ?? join(dirname(fileURLToPath(import.meta.url)), "..", "..", "..", "shared", "data");

test.beforeAll(async () => {
  const { users, scene, work } = state();
  const detections = join(work, "unsynchronised.npz");
  execFileSync(PYTHON, ["-c", [
    "import sys",
    "from anatomocap.core.synthetic.corruption import CorruptionModel",
    "from anatomocap.core.synthetic.unsynchronised import simulate_unsynchronised_scene",
    "from anatomocap.io.calibration import read_calibration",
    "from anatomocap.io.detections_npz import write_detections",
    "from anatomocap.pipeline.simulate import source_trajectories",
    "rig = read_calibration(sys.argv[1])",
    "delays = dict(zip(rig.names, (0.06, 0.086, 0.008, 0.118)))",
    "scene = simulate_unsynchronised_scene(source_trajectories(sys.argv[2]), rig, CorruptionModel.preset('default'), 0, delays_s=delays)",
    "write_detections(scene.detections, sys.argv[3])",
  ].join("\n"), join(scene, "calibration.toml"), join(SHARED, "mocap", "rris-walking.tsv"), detections]);
  const manager = await api(users.manager);
  const rig = await ok<{ id: number }>(manager.post("/api/v1/rigs", { data: { name: "phones", cameras: ["cam01", "cam02", "cam03", "cam04"], hardware_synchronised: false } }));
  const calibration = await ok<{ id: number }>(manager.post("/api/v1/calibrations", { multipart: {
    rig_id: String(rig.id),
    file: { name: "calibration.toml", mimeType: "application/toml", buffer: readFileSync(join(scene, "calibration.toml")) } } }));
  await ok(manager.post(`/api/v1/calibrations/${calibration.id}/activate`));
  const subject = await ok<{ id: number }>(manager.post("/api/v1/subjects", { data: { code: `P-${Date.now().toString(36)}` } }));
  const session = await ok<{ id: number }>(manager.post("/api/v1/sessions", { data: { subject_id: subject.id, date: "2026-12-24" } }));
  const trial = await ok<{ id: number }>(manager.post("/api/v1/trials", { data: { session_id: session.id, rig_id: rig.id, kind: "dynamic", name: "phone walk" } }));
  await ok(manager.put(`/api/v1/trials/${trial.id}/detections`, {
    headers: { "Content-Type": "application/octet-stream" }, data: readFileSync(detections) }));
  await manager.dispose();
  setup.trialId = trial.id;
});

test("the offsets found from the movement are shown in words, and a lab manager overrides them", async ({ page }) => {
  const { users, baseURL } = state();
  await signIn(page, users.manager);
  await page.goto(`${baseURL}/trials/${setup.trialId}`);
  await expect(page.getByText("not triggered together")).toBeVisible();
  await processWithDialog(page);
  await expect(page.getByLabel(/^Job \d+$/).getByTestId("job-status")).toHaveText("succeeded", { timeout: 240_000 });
  const panel = page.getByTestId("sync-panel");
  await expect(panel).toContainText("found from the person’s movement");
  // cam02 started 0.026 s after cam01 (1.3 frames at 50 fps): the words say it, to the millisecond or two.
  await expect(panel).toContainText(/cam02 started 2[5-7] ms \(1\.3 frames\) after cam01/);
  await expect(panel).toContainText(/cam03 started 5[1-3] ms \(2\.6 frames\) before cam01/);
  await expect(panel).toContainText(/cam04 started 5[7-9] ms \(2\.9 frames\) after cam01 \(confidence \d+ %\)/);
  await page.screenshot({ path: join(ARTIFACTS, "camera-timing-1280x800.png"), fullPage: true });

  await processWithDialog(page, async (dialog) => {
    await dialog.getByText("Advanced: camera timing").click();
    await dialog.getByLabel("Cameras started together?").selectOption("given");
    await expect(dialog.getByLabel("Offset of cam02 (ms)")).toHaveValue(/^2[5-7]$/);
    await dialog.getByLabel("Offset of cam02 (ms)").fill("30");
  });
  await expect(page.getByLabel(/^Job \d+$/).getByTestId("job-status")).toHaveText("succeeded", { timeout: 240_000 });
  await expect(panel).toContainText("a lab manager set their time offsets");
  await expect(panel).toContainText("cam02 started 30 ms (1.5 frames) after cam01.");

  await page.getByRole("link", { name: "Open the review" }).click();
  await expect(page.getByTestId("sync-line")).toContainText("Cameras synchronised with offsets set by a lab manager against cam01: cam02 +30 ms");
});
