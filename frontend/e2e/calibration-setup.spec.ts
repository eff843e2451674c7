/**
 * Calibration set-up on the Rigs page (issue #30, item 5), against the real service: a lab manager imports
 * the pose2sim demo's Qualisys `Calib.qca.txt` on a rig whose cameras are named like the videos (cam01…),
 * then Pose2Sim's TOML of it (cam_01…), matched and shown; the calibration page says plainly what an
 * imported file's coverage is; a rig is renamed, retired (a clinician is no longer offered it) and an
 * unused one deleted. Screenshots at 1280×800 and 1920×1080 in test-artifacts/.
 */
import { expect, test, type Page } from "@playwright/test";
import { dirname, join } from "node:path";
import { api, ARTIFACTS, ok, signIn, state } from "./helpers";

async function screenshots(page: Page, name: string): Promise<void> {
  for (const [width, height] of [[1280, 800], [1920, 1080]]) {
    await page.setViewportSize({ width, height });
    await page.screenshot({ path: join(ARTIFACTS, `${name}-${width}x${height}.png`), fullPage: true });
  }
  await page.setViewportSize({ width: 1280, height: 800 });
}

test("a lab manager imports the .qca.txt on a rig named like the videos", async ({ page }) => {
  const { users, video } = state();
  const calibrationFolder = join(dirname(video), "..", "calibration");
  const name = `demo cams ${Date.now().toString(36)}`;
  await signIn(page, users.manager);
  await page.getByRole("link", { name: "Rigs & calibrations" }).click();
  const newRig = page.getByRole("form", { name: "New rig" });
  await newRig.getByLabel("Name").fill(name);
  await newRig.getByLabel(/Cameras/).fill("cam01, cam02, cam03, cam04");
  await newRig.getByRole("button", { name: "Create rig" }).click();
  const rig = page.getByRole("article", { name: `Rig ${name}` });
  await expect(rig).toContainText("Cameras: cam01, cam02, cam03, cam04");

  await rig.getByLabel(/Upload a calibration/).setInputFiles(join(calibrationFolder, "Calib.qca.txt"));
  const qcaRow = rig.getByRole("row", { name: /Calib\.qca\.txt/ });
  await expect(qcaRow).toContainText("imported Qualisys .qca.txt");
  await expect(qcaRow).toContainText("same names");
  await rig.getByLabel(/Upload a calibration/).setInputFiles(join(calibrationFolder, "Calib_qualisys.toml"));
  const tomlRow = rig.getByRole("row", { name: /Calib_qualisys\.toml/ });
  await expect(tomlRow).toContainText("cam_01 → cam01, cam_02 → cam02, cam_03 → cam03, cam_04 → cam04");
  await expect(rig.getByRole("alert")).toHaveCount(0);
  await qcaRow.getByRole("button", { name: /Activate #/ }).click();
  await expect(qcaRow.getByText("active", { exact: true })).toBeVisible();
  await screenshots(page, "calibration-setup-rigs");

  await qcaRow.getByRole("link", { name: /^#\d+$/ }).click();
  await expect(page.getByRole("heading", { name: /Calibration #\d+ active/ })).toBeVisible();
  await expect(page.getByText("Imported from Calib.qca.txt")).toBeVisible();
  await expect(page.getByTestId("coverage-note")).toContainText("imported from a file");
  await expect(page.getByText("Imported file: no quality figures")).toHaveCount(0);
  await expect(page.getByRole("cell", { name: "cam04" })).toBeVisible();
  await expect(page.getByText(`rig ${name}`)).toBeVisible();
  await expect.poll(() => page.getByAltText("The cameras seen from above").evaluate((img: HTMLImageElement) => img.naturalWidth)).toBeGreaterThan(0);
  await screenshots(page, "calibration-setup-qca-page");

  await page.goBack();
  await tomlRow.getByRole("link", { name: /^#\d+$/ }).click();
  await expect(page.getByRole("columnheader", { name: "Name in the file" })).toBeVisible();
  await expect(page.getByRole("row", { name: /cam01 cam_01/ })).toBeVisible();
  await screenshots(page, "calibration-setup-toml-page");

  // Retiring the active calibration asks first (#30, item 10).
  await page.goBack();
  await qcaRow.getByRole("button", { name: /^Retire #\d+…$/ }).click();
  const confirm = qcaRow.getByRole("group", { name: /Retire calibration #\d+/ });
  await expect(confirm).toContainText("trials made with this one keep it");
  await expect(qcaRow.getByText("active", { exact: true })).toBeVisible();
  await confirm.getByRole("button", { name: /^Yes, retire #\d+$/ }).click();
  await expect(qcaRow.getByText("retired", { exact: true })).toBeVisible();
});

test("a lab manager renames a rig, says its cameras are not triggered together, retires it, and deletes one nothing refers to", async ({ page }) => {
  const { users } = state();
  const suffix = Date.now().toString(36);
  const manager = await api(users.manager);
  await ok(manager.post("/api/v1/rigs", { data: { name: `old rig ${suffix}`, cameras: ["cam01", "cam02"] } }));
  await manager.dispose();
  await signIn(page, users.manager);
  await page.getByRole("link", { name: "Rigs & calibrations" }).click();
  let rig = page.getByRole("article", { name: `Rig old rig ${suffix}` });
  await rig.getByRole("button", { name: "Rename" }).click();
  await rig.getByLabel("New name").fill(`retired rig ${suffix}`);
  await rig.getByRole("button", { name: "Save name" }).click();
  rig = page.getByRole("article", { name: `Rig retired rig ${suffix}` });
  // Not triggered together: its trials' processing then finds the cameras' offsets from the movement.
  await expect(rig.getByRole("checkbox", { name: "Cameras triggered together" })).toBeChecked();
  await rig.getByRole("checkbox", { name: "Cameras triggered together" }).click(); // saved, then shown
  await expect(rig.getByRole("checkbox", { name: "Cameras triggered together" })).not.toBeChecked();
  const reader = await api(users.manager);
  const rigs = await ok<{ items: { name: string; hardware_synchronised: boolean }[] }>(reader.get("/api/v1/rigs"));
  expect(rigs.items.find((r) => r.name === `retired rig ${suffix}`)?.hardware_synchronised).toBe(false);
  await reader.dispose();
  await rig.getByRole("button", { name: "Retire rig" }).click();
  await expect(rig.getByRole("group", { name: "Confirm" })).toContainText("hidden from new trials");
  await rig.getByRole("button", { name: "Yes, retire" }).click();
  await expect(rig.getByText("retired", { exact: true })).toBeVisible();
  await expect(rig.getByLabel(/Upload a calibration/)).toHaveCount(0);
  await screenshots(page, "calibration-setup-retired");

  const clinician = await api(users.clinician);
  const offered = await ok<{ items: { name: string }[] }>(clinician.get("/api/v1/rigs"));
  expect(offered.items.map((r) => r.name)).not.toContain(`retired rig ${suffix}`);
  await clinician.dispose();

  await rig.getByRole("button", { name: "Delete rig" }).click();
  await rig.getByRole("button", { name: "Yes, delete" }).click();
  await expect(page.getByRole("article", { name: `Rig retired rig ${suffix}` })).toHaveCount(0);
});
