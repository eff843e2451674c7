/**
 * The trial report's `calibration_coverage` (issue 17): how many triangulated points rely on a ray through an
 * image region the calibration points never covered (there the lens model extrapolates), as a plain note for
 * the review, naming the markers most affected and, where the service recorded them, their frames.
 */
import type { CalibrationCoverage } from "../../api/types";

export interface CoverageNote {
  text: string;
  /** The markers with flagged points, most affected first, with their share and frame ranges. */
  markers: { name: string; share: number; frames: string }[];
}

const MAX_MARKERS = 5;

function frameRanges(ranges: number[][] | undefined): string {
  if (!ranges || ranges.length === 0) return "";
  const shown = ranges.slice(0, 3).map(([a, b]) => (a === b ? `${a}` : `${a}–${b}`)).join(", ");
  return ranges.length > 3 ? `frames ${shown}, …` : `frames ${shown}`;
}

/** The note to show, or null when no triangulated point is outside the covered regions (or nothing is known). */
export function coverageNote(coverage: CalibrationCoverage | null | undefined): CoverageNote | null {
  if (!coverage || !coverage.share_uncovered || coverage.n_uncovered === 0) return null;
  const markers = Object.entries(coverage.per_marker)
    .filter((entry): entry is [string, number] => typeof entry[1] === "number" && entry[1] > 0)
    .sort((a, b) => b[1] - a[1])
    .slice(0, MAX_MARKERS)
    .map(([name, share]) => ({ name, share, frames: frameRanges(coverage.uncovered_frames?.[name]) }));
  const percent = (100 * coverage.share_uncovered).toFixed(1);
  return {
    text: `${percent} % of the triangulated points (${coverage.n_uncovered} of ${coverage.n_points}) use a camera ray `
      + "through an image region the calibration did not cover: the lens model extrapolates there, so treat those "
      + "points with care.",
    markers,
  };
}
