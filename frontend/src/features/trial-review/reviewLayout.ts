/**
 * What the review page lays out from the selection: which selected markers get a chart (all of them up to
 * `MAX_CHARTS`, the rest named in a notice), and the marker list grouped by where each marker comes from
 * (keypoints the detector found, markers the augmenter added), from the report's `marker_set.sources`.
 */

/** Charts drawn at most: each is an ECharts canvas, and more than a dozen make a frame step slow. */
export const MAX_CHARTS = 12;

export interface ChartChoice {
  /** Selected markers that get a chart, in the order selected. */
  charted: string[];
  /** Selected markers beyond `MAX_CHARTS`, not charted. */
  leftOut: string[];
  /** A sentence for the page when some are left out, else null. */
  notice: string | null;
}

export function chartChoice(selected: readonly string[], max = MAX_CHARTS): ChartChoice {
  const charted = selected.slice(0, max);
  const leftOut = selected.slice(max);
  const notice = leftOut.length === 0 ? null
    : `${selected.length} markers are selected and ${max} charts fit on this page: ${leftOut.join(", ")} `
      + `${leftOut.length === 1 ? "is" : "are"} not charted. Deselect some markers to chart ${leftOut.length === 1 ? "it" : "them"}.`;
  return { charted, leftOut, notice };
}

export type MarkerSource = "detected" | "augmented";

export interface MarkerGroup {
  /** Heading of the group, e.g. "Detected keypoints". */
  title: string;
  names: string[];
}

const GROUP_TITLES: Record<MarkerSource | "other", string> = {
  detected: "Detected keypoints", augmented: "Augmented markers", other: "Other markers",
};

/**
 * The marker names in groups by source, each group in the trial's order; one group "Markers" when the
 * result says nothing of its sources (or all come from one source). Empty groups are left out.
 */
export function markerGroups(names: readonly string[], sources: Partial<Record<string, MarkerSource>> | null | undefined): MarkerGroup[] {
  const byKind: Record<MarkerSource | "other", string[]> = { detected: [], augmented: [], other: [] };
  for (const name of names) byKind[sources?.[name] ?? "other"].push(name);
  const groups = (Object.keys(byKind) as (MarkerSource | "other")[])
    .filter((kind) => byKind[kind].length > 0)
    .map((kind) => ({ title: GROUP_TITLES[kind], names: byKind[kind] }));
  return groups.length > 1 ? groups : [{ title: "Markers", names: [...names] }];
}
