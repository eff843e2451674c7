/**
 * Starts the real service for the flows: a fresh data folder, the database migrated, three users (admin,
 * lab manager, clinician of one lab) made with `anatomocap users create`, a SIMULATED 4-camera scene from the
 * real recording ../shared/data/mocap/rris-walking.tsv (`anatomocap simulate`), then `anatomocap serve`.
 * What the tests need goes to the environment (inherited by the test workers) and e2e/.state.json.
 */
import { execFileSync, spawn } from "node:child_process";
import { existsSync, mkdtempSync, openSync, writeFileSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const HERE = dirname(fileURLToPath(import.meta.url));
export const REPO = resolve(HERE, "../..");
export const STATE = join(HERE, ".state.json");
const BIN = join(REPO, ".venv/bin/anatomocap");

function freePort(): Promise<number> {
  return new Promise((done, fail) => {
    const server = createServer();
    server.once("error", fail);
    server.listen(0, "127.0.0.1", () => {
      const { port } = server.address() as { port: number };
      server.close(() => done(port));
    });
  });
}

async function waitForHealth(url: string, seconds: number): Promise<void> {
  const deadline = Date.now() + seconds * 1000;
  while (Date.now() < deadline) {
    try {
      if ((await fetch(url)).ok) return;
    } catch {
      // not up yet
    }
    await new Promise((r) => setTimeout(r, 500));
  }
  throw new Error(`the service did not answer ${url} within ${seconds} s`);
}

export default async function globalSetup(): Promise<void> {
  const shared = process.env.ANATOMOCAP_SHARED_DATA ?? join(REPO, "..", "shared", "data");
  const recording = join(shared, "mocap", "rris-walking.tsv");
  const video = join(shared, "video", "pose2sim-demo", "videos", "cam01.mp4");
  if (!existsSync(recording) || !existsSync(video)) {
    throw new Error(`the flows need the real recordings ${recording} and ${video} (set ANATOMOCAP_SHARED_DATA)`);
  }
  const work = mkdtempSync(join(tmpdir(), "anatomocap-e2e-"));
  const dataDir = join(work, "data");
  const env = { ...process.env, ANATOMOCAP_DATA_DIR: dataDir, ANATOMOCAP_ARGON2_TIME_COST: "1", ANATOMOCAP_ARGON2_MEMORY_KIB: "1024" };
  execFileSync(BIN, ["db", "upgrade"], { env, stdio: "inherit" });
  const users = { admin: "e2e-admin", manager: "e2e-manager", clinician: "e2e-clinician" };
  const password = `e2e-${Math.random().toString(36).slice(2)}-pass`;
  execFileSync(BIN, ["users", "create", users.admin, "--role", "admin"], { env, input: `${password}\n` });
  execFileSync(BIN, ["users", "create", users.manager, "--role", "lab_manager", "--lab", "gait lab"], { env, input: `${password}\n` });
  execFileSync(BIN, ["users", "create", users.clinician, "--role", "clinician", "--lab", "gait lab"], { env, input: `${password}\n` });
  const scene = join(work, "scene");
  execFileSync(BIN, ["simulate", recording, "-o", scene, "--cameras", "4"], { env, stdio: "inherit" });
  // A video that fits the scene's 1920×1200 cameras (3 noise frames, Motion-JPEG, ≈2.7 MB: two upload chunks).
  const fitVideo = join(work, "fit-cam.avi");
  execFileSync(join(REPO, ".venv/bin/python"), ["-c", [
    "import sys, cv2, numpy as np",
    "w = cv2.VideoWriter(sys.argv[1], cv2.VideoWriter_fourcc(*'MJPG'), 50.0, (1920, 1200))",
    "rng = np.random.default_rng(0)",
    "[w.write(rng.integers(0, 256, (1200, 1920, 3), dtype=np.uint8)) for _ in range(3)]",
    "w.release()"].join("\n"), fitVideo], { env, stdio: "inherit" });
  const [port, viewerPort] = [await freePort(), await freePort()];
  const log = openSync(join(work, "serve.log"), "a");
  const serve = spawn(BIN, ["serve", "--no-example", "--port", String(port), "--viewer-port", String(viewerPort), "--data-dir", dataDir],
                      { env, stdio: ["ignore", log, log], detached: true });
  const baseURL = `http://127.0.0.1:${port}`;
  await waitForHealth(`${baseURL}/api/v1/health`, 90);
  const state = { baseURL, pid: serve.pid, work, password, users, scene, video, fitVideo, log: join(work, "serve.log") };
  writeFileSync(STATE, JSON.stringify(state, null, 1));
  process.env.E2E_STATE = STATE;
}
