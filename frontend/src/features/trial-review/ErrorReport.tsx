/** The error report of a validation trial: accuracy profile with AUC, per-marker box plots, the table of
 * per-marker errors and the camera-subset study. */
import { boxRows, linearScale, linePath, type MarkerErrorStats } from "./plotData";

export interface ErrorsSection {
  markers: string[];
  overall: MarkerErrorStats & { auc?: number | null };
  per_marker: Record<string, MarkerErrorStats>;
  accuracy_profile: { thresholds_mm: number[]; share: (number | null)[]; auc: number | null; n_ground_truth: number };
}

interface SubsetRow {
  n_cameras: number;
  n_combinations: number;
  best: { camera_names: string[]; mean_mm: number | null; median_mm: number | null };
  worst: { camera_names: string[]; mean_mm: number | null; median_mm: number | null };
}

export interface TrialReportDocument {
  simulated: boolean;
  n_frames: number;
  markers: ErrorsSection | null;
  subset_study: { per_size: SubsetRow[] } | null;
  triangulation_quality: { overall: Record<string, number | null> } | null;
  notes: string[];
}

const fmt = (v: number | null | undefined, digits = 1) => (v === null || v === undefined ? "—" : v.toFixed(digits));

export function ErrorReport({ report, selected, onSelect }: { report: TrialReportDocument; selected: string[]; onSelect: (label: string) => void }) {
  const errors = report.markers;
  if (!errors) {
    return <p className="muted">No ground truth for this trial: upload the marker-based recording (validation trials) for an error report.</p>;
  }
  return (
    <div className="error-report">
      <AccuracyProfile profile={errors.accuracy_profile} />
      <BoxPlots perMarker={errors.per_marker} selected={selected} onSelect={onSelect} />
      <table aria-label="Per-marker errors">
        <thead><tr><th>Marker</th><th>Mean (mm)</th><th>Median (mm)</th><th>p95 (mm)</th><th>Coverage</th></tr></thead>
        <tbody>
          <tr className="overall"><td>all</td><td>{fmt(errors.overall.mean_mm)}</td><td>{fmt(errors.overall.median_mm)}</td>
            <td>{fmt(errors.overall.p95_mm)}</td><td>{fmt((errors.overall.coverage ?? 0) * 100, 0)} %</td></tr>
          {Object.entries(errors.per_marker).map(([label, s]) => (
            <tr key={label} className={selected.includes(label) ? "selected" : ""}>
              <td><button type="button" className="link" onClick={() => onSelect(label)} aria-pressed={selected.includes(label)}>{label}</button></td>
              <td>{fmt(s.mean_mm)}</td><td>{fmt(s.median_mm)}</td><td>{fmt(s.p95_mm)}</td><td>{fmt((s.coverage ?? 0) * 100, 0)} %</td>
            </tr>
          ))}
        </tbody>
      </table>
      {report.subset_study && (
        <table aria-label="Camera-subset study">
          <caption>Camera subsets: best and worst combination per number of cameras (mean error)</caption>
          <thead><tr><th>Cameras</th><th>Combinations</th><th>Best</th><th>Mean (mm)</th><th>Worst</th><th>Mean (mm)</th></tr></thead>
          <tbody>
            {report.subset_study.per_size.map((row) => (
              <tr key={row.n_cameras}>
                <td>{row.n_cameras}</td><td>{row.n_combinations}</td>
                <td>{row.best.camera_names.join(", ")}</td><td>{fmt(row.best.mean_mm)}</td>
                <td>{row.worst.camera_names.join(", ")}</td><td>{fmt(row.worst.mean_mm)}</td>
              </tr>
            ))}
          </tbody>
        </table>
      )}
    </div>
  );
}

function AccuracyProfile({ profile }: { profile: ErrorsSection["accuracy_profile"] }) {
  const W = 360;
  const H = 200;
  const maxT = profile.thresholds_mm[profile.thresholds_mm.length - 1] ?? 100;
  const x = linearScale([0, maxT], [40, W - 10]);
  const y = linearScale([0, 1], [H - 28, 10]);
  const path = linePath(profile.share, (i) => x(profile.thresholds_mm[i]), y);
  return (
    <figure className="plot">
      <svg viewBox={`0 0 ${W} ${H}`} role="img" aria-label="Accuracy profile">
        <line x1={40} x2={40} y1={10} y2={H - 28} className="axis" />
        <line x1={40} x2={W - 10} y1={H - 28} y2={H - 28} className="axis" />
        <text x={36} y={16} className="tick" textAnchor="end">100 %</text>
        <text x={36} y={H - 28} className="tick" textAnchor="end">0</text>
        <text x={W - 10} y={H - 12} className="tick" textAnchor="end">{maxT} mm</text>
        <path d={path} className="series" stroke="#1e64c8" />
      </svg>
      <figcaption>Accuracy profile: share of ground-truth samples within each error; AUC {fmt(profile.auc, 3)} (of 1, to {maxT} mm)</figcaption>
    </figure>
  );
}

function BoxPlots({ perMarker, selected, onSelect }: { perMarker: Record<string, MarkerErrorStats>; selected: string[]; onSelect: (label: string) => void }) {
  const rows = boxRows(perMarker);
  const W = 560;
  const rowH = 14;
  const H = rows.length * rowH + 30;
  const top = Math.max(...rows.map((r) => r.max), 1);
  const x = linearScale([0, top], [60, W - 10]);
  return (
    <figure className="plot">
      <svg viewBox={`0 0 ${W} ${H}`} role="img" aria-label="Per-marker error box plots">
        {rows.map((r, i) => {
          const cy = 10 + i * rowH + rowH / 2;
          const on = selected.includes(r.label);
          return (
            <g key={r.label} className={on ? "box selected" : "box"} onClick={() => onSelect(r.label)}>
              <text x={56} y={cy + 4} className="tick" textAnchor="end">{r.label}</text>
              <line x1={x(r.min)} x2={x(r.max)} y1={cy} y2={cy} className="whisker" />
              <rect x={x(r.q1)} width={Math.max(x(r.q3) - x(r.q1), 1)} y={cy - 5} height={10} className="iqr" />
              <line x1={x(r.median)} x2={x(r.median)} y1={cy - 5} y2={cy + 5} className="median" />
              <title>{`${r.label}: median ${r.median.toFixed(1)} mm, IQR ${r.q1.toFixed(1)}–${r.q3.toFixed(1)}, range ${r.min.toFixed(1)}–${r.max.toFixed(1)}`}</title>
            </g>
          );
        })}
        <text x={W - 10} y={H - 6} className="tick" textAnchor="end">{top.toFixed(0)} mm</text>
        <text x={60} y={H - 6} className="tick">0</text>
      </svg>
      <figcaption>Errors per marker (box: quartiles, line: median, whiskers: min–max), largest median first</figcaption>
    </figure>
  );
}
