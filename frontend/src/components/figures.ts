/** Figures as text, the same on every page. */
import type { Stat } from "../api/types";

/** A spatiotemporal figure as text: `mean ± sd (n)`, a plain number, or a dash. */
export function statText(value: Stat | number | null | undefined, digits = 2): string {
  if (value === null || value === undefined) return "—";
  if (typeof value === "number") return value.toFixed(digits);
  return `${value.mean.toFixed(digits)} ± ${value.sd.toFixed(digits)} (n = ${value.n})`;
}
