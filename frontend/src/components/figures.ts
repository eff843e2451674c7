/** Figures and recorded names as text, the same on every page. */
import type { Stat } from "../api/types";

/** A spatiotemporal figure as text: `mean ± sd (n)`, a plain number, or a dash. */
export function statText(value: Stat | number | null | undefined, digits = 2): string {
  if (value === null || value === undefined) return "—";
  if (typeof value === "number") return value.toFixed(digits);
  return `${value.mean.toFixed(digits)} ± ${value.sd.toFixed(digits)} (n = ${value.n})`;
}

const CALIBRATION_METHODS: Record<string, string> = {
  "toml-import": "imported .toml", "qca-import": "imported Qualisys .qca.txt", mocap: "wand (mocap-assisted)",
};

/** How a calibration was made, for people: `toml-import` → “imported .toml”. */
export function calibrationMethodLabel(method: string): string {
  return CALIBRATION_METHODS[method] ?? method;
}
