/**
 * The error report of a validation trial (ECharts): the accuracy profile with its AUC, per-marker and
 * per-joint-centre box plots, sortable tables with mean, median, std, p95, max and coverage, the
 * camera-subset study, and the service's own plots (PNG).
 */
import { useQuery } from "@tanstack/react-query";
import { memo, useMemo, useState } from "react";
import { API_BASE, api, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import type { ErrorsSection, ErrorStats, TrialReportDocument } from "../../api/types";
import { EChart, type ChartOption } from "../../components/charts/EChart";
import { boxRows, sortErrorRows, type ErrorColumn } from "./plotData";

const fmt = (v: number | null | undefined, digits = 1) => (v === null || v === undefined ? "—" : v.toFixed(digits));

interface ReportProps {
  trialId: number;
  report: TrialReportDocument;
  selected: string[];
  onSelect: (label: string) => void;
}

/** The report; a memo, so that a frame step of the review (which leaves its props alone) does not redraw it. */
export const ErrorReport = memo(function ErrorReport({ trialId, report, selected, onSelect }: ReportProps) {
  const errors = report.markers;
  if (!errors) {
    return <p className="muted">No ground truth for this trial: upload the marker-based recording (validation trials) for an error report.</p>;
  }
  return (
    <div className="error-report">
      <div className="report-row">
        {/* The profile and the box plot beside the table: together about the table's height, no empty column. */}
        <div className="report-column">
          <AccuracyProfile profile={errors.accuracy_profile} />
          <BoxPlot title="Errors per marker" perMarker={errors.per_marker} selected={selected} onSelect={onSelect} />
        </div>
        <ErrorTable title="Per-marker errors" section={errors} selected={selected} onSelect={onSelect} />
      </div>
      {report.joint_centres && (
        <div className="report-row">
          <BoxPlot title="Errors per joint centre" perMarker={report.joint_centres.per_marker} selected={[]} />
          <ErrorTable title="Joint-centre errors" section={report.joint_centres} selected={[]} />
        </div>
      )}
      {report.subset_study && (
        <table aria-label="Camera-subset study" className="card-table">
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
      <ServerPlots trialId={trialId} />
    </div>
  );
});

const COLUMNS: { key: ErrorColumn; label: string }[] = [
  { key: "label", label: "Name" }, { key: "mean_mm", label: "Mean (mm)" }, { key: "median_mm", label: "Median (mm)" },
  { key: "std_mm", label: "Std (mm)" }, { key: "p95_mm", label: "p95 (mm)" }, { key: "max_mm", label: "Max (mm)" },
  { key: "coverage", label: "Coverage" },
];

function ErrorTable({ title, section, selected, onSelect }: { title: string; section: ErrorsSection; selected: string[]; onSelect?: (label: string) => void }) {
  const [sort, setSort] = useState<{ column: ErrorColumn; descending: boolean }>({ column: "mean_mm", descending: true });
  const rows = useMemo(() => sortErrorRows(section.per_marker, sort.column, sort.descending), [section, sort]);
  const cells = (s: ErrorStats) => (
    <>
      <td>{fmt(s.mean_mm)}</td><td>{fmt(s.median_mm)}</td><td>{fmt(s.std_mm)}</td><td>{fmt(s.p95_mm)}</td><td>{fmt(s.max_mm)}</td>
      <td>{s.coverage === null || s.coverage === undefined ? "—" : `${(s.coverage * 100).toFixed(0)} %`}</td>
    </>
  );
  return (
    <div className="table-scroll">
      <table aria-label={title} className="card-table sortable">
        <caption>{title} (choose a heading to sort)</caption>
        <thead>
          <tr>
            {COLUMNS.map((c) => (
              <th key={c.key} aria-sort={sort.column === c.key ? (sort.descending ? "descending" : "ascending") : "none"}>
                <button type="button" className="link" onClick={() => setSort({ column: c.key, descending: sort.column === c.key ? !sort.descending : c.key !== "label" })}>
                  {c.label}{sort.column === c.key ? (sort.descending ? " ▼" : " ▲") : ""}
                </button>
              </th>
            ))}
          </tr>
        </thead>
        <tbody>
          <tr className="overall"><td><strong>all</strong></td>{cells(section.overall)}</tr>
          {rows.map(({ label, stats }) => (
            <tr key={label} className={selected.includes(label) ? "selected" : ""}>
              <td>{onSelect
                ? <button type="button" className="link" onClick={() => onSelect(label)} aria-pressed={selected.includes(label)}>{label}</button>
                : label}</td>
              {cells(stats)}
            </tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}

function AccuracyProfile({ profile }: { profile: ErrorsSection["accuracy_profile"] }) {
  const maxT = profile.thresholds_mm[profile.thresholds_mm.length - 1] ?? 100;
  const option = useMemo<ChartOption>(() => ({
    animation: false,
    grid: { left: 56, right: 20, top: 20, bottom: 48 },
    tooltip: { trigger: "axis", valueFormatter: (v: unknown) => (typeof v === "number" ? `${v.toFixed(1)} %` : "—") },
    xAxis: { type: "value", name: "error threshold (mm)", nameLocation: "middle", nameGap: 28, min: 0, max: maxT },
    yAxis: { type: "value", name: "share within (%)", nameLocation: "middle", nameGap: 40, min: 0, max: 100 },
    dataZoom: [{ type: "inside", xAxisIndex: 0, filterMode: "none" }],
    series: [{ name: "share within", type: "line", showSymbol: false, color: "#1e64c8", areaStyle: { opacity: 0.12 },
               data: profile.share.map((s, i) => [profile.thresholds_mm[i], s === null ? null : s * 100]) }],
  }), [profile, maxT]);
  return (
    <figure className="plot">
      <EChart option={option} label="Accuracy profile" className="chart chart-profile" />
      <figcaption>Accuracy profile: share of ground-truth samples within each error; AUC {fmt(profile.auc, 3)} (of 1, to {maxT} mm)</figcaption>
    </figure>
  );
}

function BoxPlot({ title, perMarker, selected, onSelect }: { title: string; perMarker: Record<string, ErrorStats>; selected: string[]; onSelect?: (label: string) => void }) {
  const rows = useMemo(() => boxRows(perMarker).reverse(), [perMarker]);
  const option = useMemo<ChartOption>(() => ({
    animation: false,
    grid: { left: 80, right: 24, top: 16, bottom: 48 },
    tooltip: {
      trigger: "item",
      formatter: (p: { name: string; seriesType: string; data: number[] | { value: number[] } }) => {
        const row = rows.find((r) => r.label === p.name);
        return row ? `<b>${row.label}</b><br/>median ${row.median.toFixed(1)} mm · mean ${row.mean.toFixed(1)} mm<br/>`
          + `quartiles ${row.q1.toFixed(1)}–${row.q3.toFixed(1)} mm<br/>range ${row.min.toFixed(1)}–${row.max.toFixed(1)} mm` : p.name;
      },
    },
    legend: { top: 0, right: 8, data: ["errors", "mean"] },
    xAxis: { type: "value", name: "error (mm)", nameLocation: "middle", nameGap: 28, min: 0 },
    yAxis: { type: "category", data: rows.map((r) => r.label), axisLabel: { fontSize: 12, interval: 0 } },
    dataZoom: [{ type: "inside", xAxisIndex: 0, filterMode: "none" }],
    series: [
      { name: "errors", type: "boxplot", boxWidth: [4, 12],
        data: rows.map((r) => ({ name: r.label, value: [r.min, r.q1, r.median, r.q3, r.max],
                                 itemStyle: selected.includes(r.label) ? { color: "#ffcc80", borderColor: "#ff8c00", borderWidth: 2 } : { color: "#d7e5f5", borderColor: "#1e64c8" } })) },
      { name: "mean", type: "scatter", symbolSize: 6, color: "#0d2a4d", data: rows.map((r) => [r.mean, r.label]) },
    ],
  }), [rows, selected]);
  const height = Math.max(rows.length * 18 + 72, 180);
  return (
    <figure className="plot">
      <figcaption className="plot-heading">{title} (box: quartiles, line: median, whiskers: min–max, dot: mean), largest median at the top{onSelect ? "; click a box to select the marker" : ""}</figcaption>
      <EChart option={option} label={title} style={{ height }} className="chart"
              onItemClick={onSelect ? (name) => onSelect(name) : undefined} />
    </figure>
  );
}

function ServerPlots({ trialId }: { trialId: number }) {
  const plots = useQuery({
    queryKey: queryKeys.reportPlots(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/report/plots", { params: { path: { trial_id: trialId } } })),
  });
  if (!plots.data || plots.data.length === 0) return null;
  return (
    <details className="card server-plots">
      <summary>The service’s report plots ({plots.data.length}, PNG, as in the exported report)</summary>
      <div className="server-plot-grid">
        {plots.data.map((name) => (
          <figure key={name} className="plot">
            <img src={`${API_BASE}/trials/${trialId}/report/plots/${encodeURIComponent(name)}`} alt={`Report plot ${name.replaceAll("_", " ")}`} loading="lazy" />
            <figcaption>{name.replaceAll("_", " ")}</figcaption>
          </figure>
        ))}
      </div>
    </details>
  );
}
