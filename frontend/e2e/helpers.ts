/** What the flows share: the service started by global-setup, and signing in through the page. */
import { expect, request as apiRequest, type APIRequestContext, type APIResponse, type Locator, type Page } from "@playwright/test";
import { readFileSync } from "node:fs";
import { basename, dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

export interface E2eState {
  baseURL: string;
  password: string;
  users: { admin: string; manager: string; clinician: string };
  scene: string;
  video: string;
  /** A real video that fits the scene's cameras (1920×1200). */
  fitVideo: string;
  log: string;
  /** The run's scratch folder (outside the repository). */
  work: string;
}

const HERE = dirname(fileURLToPath(import.meta.url));
export const state = (): E2eState => JSON.parse(readFileSync(process.env.E2E_STATE ?? join(HERE, ".state.json"), "utf8"));
export const ARTIFACTS = join(HERE, "..", "test-artifacts");
/** The project's Python, for flows that make files with the service's own writers. */
export const PYTHON = join(HERE, "..", "..", ".venv", "bin", "python");

export async function signIn(page: Page, username: string): Promise<void> {
  const { baseURL, password } = state();
  await page.goto(`${baseURL}/sign-in`);
  await page.getByLabel("Username").fill(username);
  await page.getByLabel("Password").fill(password);
  await page.getByRole("button", { name: "Sign in" }).click();
  await expect(page.getByRole("button", { name: "Sign out" })).toBeVisible();
}

/** An API client signed in as ``user`` with a bearer token (for setting up what a flow starts from). */
export async function api(user: string): Promise<APIRequestContext> {
  const { baseURL, password } = state();
  const anonymous = await apiRequest.newContext({ baseURL });
  const token = (await (await anonymous.post("/api/v1/auth/token", { form: { username: user, password } })).json()).access_token;
  await anonymous.dispose();
  return apiRequest.newContext({ baseURL, extraHTTPHeaders: { Authorization: `Bearer ${token}` } });
}

/** The JSON of a successful response; throws with the status and body otherwise. */
export async function ok<T>(response: Promise<APIResponse>): Promise<T> {
  const answer = await response;
  if (!answer.ok()) throw new Error(`${answer.url()}: ${answer.status()} ${await answer.text()}`);
  return (await answer.json()) as T;
}

/** A rig named `name` (cameras named `cameras`, or by its calibration) with the calibration file at `path` active; its id. */
export async function rigWithCalibration(manager: APIRequestContext, name: string, path: string, cameras: string[] = []): Promise<number> {
  const rig = await ok<{ id: number }>(manager.post("/api/v1/rigs", { data: { name, cameras } }));
  const calibration = await ok<{ id: number }>(manager.post("/api/v1/calibrations", { multipart: {
    rig_id: String(rig.id), file: { name: basename(path), mimeType: "application/toml", buffer: readFileSync(path) } } }));
  await ok(manager.post(`/api/v1/calibrations/${calibration.id}/activate`));
  return rig.id;
}

/** Open the trial page's processing dialog and start the job with its defaults (or after ``adjust``). */
export async function processWithDialog(page: Page, adjust?: (dialog: Locator) => Promise<void>): Promise<void> {
  await page.getByRole("button", { name: /^Process (the trial|again)…$/ }).click();
  const dialog = page.getByRole("dialog", { name: /^Process the trial/ });
  await expect(dialog).toBeVisible();
  if (adjust) await adjust(dialog);
  await dialog.getByRole("button", { name: "Start processing" }).click();
  await expect(dialog).toBeHidden();
}
