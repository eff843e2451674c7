/** Stops the service started by global-setup (its whole process group: API, viewer and worker). */
import { existsSync, readFileSync, rmSync } from "node:fs";
import { STATE } from "./global-setup";

export default async function globalTeardown(): Promise<void> {
  if (!existsSync(STATE)) return;
  const state = JSON.parse(readFileSync(STATE, "utf8")) as { pid: number; work: string };
  try {
    process.kill(-state.pid, "SIGTERM");
  } catch {
    // already gone
  }
  const deadline = Date.now() + 30_000;
  while (Date.now() < deadline) {
    try {
      process.kill(-state.pid, 0);
      await new Promise((r) => setTimeout(r, 250));
    } catch {
      break;
    }
  }
  rmSync(state.work, { recursive: true, force: true });
  rmSync(STATE, { force: true });
}
