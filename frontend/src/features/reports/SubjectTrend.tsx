/**
 * A subject's sessions over time (issue 33): walking speed, cadence and knee range of motion per side from each
 * session's gait report, as three small charts over the sessions' dates and a table. A session without a
 * report yet (no walk with joint angles) is listed and says so. The subject page links the sessions; this
 * table repeats their dates only.
 */
import { useQuery } from "@tanstack/react-query";
import { useMemo } from "react";
import { api, unwrap } from "../../api/client";
import { ApiError } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import type { SessionReport } from "../../api/types";
import { EChart, type ChartOption } from "../../components/charts/EChart";
import { ProblemAlert } from "../../components/ProblemAlert";
import { SIDE_COLORS, SIDES, TREND_METRICS, trendLine, trendPoints, type TrendPoint } from "./reportData";

/** The report of each session of the subject; null for a session that has none yet (409 `report-not-ready`). */
async function sessionsWithReports(subjectId: number) {
  const sessions = (await unwrap(await api.GET("/api/v1/sessions", { params: { query: { subject_id: subjectId, limit: 200 } } }))).items;
  return Promise.all(sessions.map(async (session) => {
    try {
      const report: SessionReport | null = await unwrap(await api.GET("/api/v1/sessions/{session_id}/report", { params: { path: { session_id: session.id } } }));
      return { session, report };
    } catch (error) {
      if (error instanceof ApiError && error.problem.type === "report-not-ready") return { session, report: null };
      throw error;
    }
  }));
}

export function SubjectTrend({ subjectId }: { subjectId: number }) {
  const trend = useQuery({
    queryKey: queryKeys.subjectTrend(subjectId),
    queryFn: async () => trendPoints(await sessionsWithReports(subjectId)),
  });
  const points = trend.data ?? [];
  const reported = points.filter((p) => p.values);
  return (
    <section aria-label="Sessions over time">
      <h2>Sessions over time</h2>
      <ProblemAlert error={trend.error} action="Loading the sessions’ reports" />
      {trend.isPending && <p className="loading">Loading the sessions’ reports…</p>}
      {trend.data && reported.length === 0 && (
        <p className="muted" data-testid="no-trend">No session of this subject has a gait report yet: process a walking trial of a session with “Joint angles” ticked.</p>
      )}
      {reported.length > 0 && (
        <>
          <p className="muted">Each session’s mean over the cycles of its trials used, right and left; the knee’s range of motion is that of its mean curve.</p>
          <div className="plots trend-plots">
            {TREND_METRICS.map((metric) => <TrendPlot key={metric.key} points={points} metric={metric} />)}
          </div>
        </>
      )}
      {points.length > 0 && <TrendTable points={points} />}
    </section>
  );
}

function TrendPlot({ points, metric }: { points: TrendPoint[]; metric: (typeof TREND_METRICS)[number] }) {
  const title = `${metric.title} (${metric.unit})`;
  const option = useMemo<ChartOption>(() => ({
    animation: false,
    legend: { bottom: 0, textStyle: { fontSize: 11 } },
    grid: { left: 56, right: 20, top: 16, bottom: 56 },
    tooltip: { trigger: "axis", valueFormatter: (v: unknown) => (typeof v === "number" ? `${v.toFixed(metric.digits)} ${metric.unit}` : "—") },
    xAxis: { type: "time", axisLabel: { hideOverlap: true, fontSize: 11, formatter: { year: "{yyyy}", month: "{MMM} {yyyy}", day: "{d} {MMM}" } } },
    yAxis: { type: "value", name: metric.unit, nameLocation: "middle", nameGap: 40, scale: true },
    series: SIDES.map((side) => ({ name: side, type: "line", color: SIDE_COLORS[side], symbolSize: 7, data: trendLine(points, metric.key, side) })),
  }), [points, metric]);
  return (
    <figure className="plot">
      <h3 className="plot-title">{title}</h3>
      <EChart option={option} label={`${title} over the sessions`} className="chart" />
    </figure>
  );
}

function TrendTable({ points }: { points: TrendPoint[] }) {
  const sides = (values: Record<string, number | null> | undefined, digits: number) =>
    SIDES.map((side) => values?.[side]?.toFixed(digits) ?? "—").join(" / ");
  return (
    <div className="table-scroll">
      <table aria-label="Sessions over time" className="card-table">
        <caption>Sessions in date order (right / left)</caption>
        <thead><tr><th>Session</th>{TREND_METRICS.map((m) => <th key={m.key}>{m.title} ({m.unit})</th>)}</tr></thead>
        <tbody>
          {points.map((p) => (
            <tr key={p.session.id}>
              <td>{p.session.date}{p.session.condition ? ` — ${p.session.condition}` : ""}</td>
              {p.values
                ? TREND_METRICS.map((m) => <td key={m.key}>{sides(p.values![m.key], m.digits)}</td>)
                : <td colSpan={TREND_METRICS.length} className="muted">no gait report yet (no walk with joint angles)</td>}
            </tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}
