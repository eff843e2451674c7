/**
 * A session's gait report on its page (issue 33's `GET /sessions/{id}/report`): the subject and session,
 * gait parameters per side (mean ± SD over the cycles, symmetry), the curves of the pelvis, hip, knee and ankle
 * in three planes against the lab's reference band, data quality per trial, the trials used (a trial can be
 * left out and put back), the PDF, and “Compare with…” another session of the subject: its curves overlaid and
 * the parameters' differences against the minimal detectable change. The compared session is in the address
 * (`?compare=12`), so that a comparison can be shared. A lab manager adds the session to the lab's reference
 * group here, or takes it out.
 */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useMemo } from "react";
import { isManager, useAuth } from "../../app/auth";
import { API_BASE, api, unwrap } from "../../api/client";
import { asProblem } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import type { CurveSet, SessionRecord, SessionReport as Report } from "../../api/types";
import { cycleChartOption } from "../../components/charts/cycleBands";
import { EChart, type ChartOption } from "../../components/charts/EChart";
import { Select } from "../../components/Field";
import { calibrationMethodLabel, statText } from "../../components/figures";
import { ProblemAlert } from "../../components/ProblemAlert";
import { useUrlFilter } from "../../components/useUrlFilter";
import {
  canLeaveOut, compareChoices, curveSeries, curveTitle, cyclesText, differenceRows, digitsOf, matchingCurve, mdcVerdict,
  orderedCurves, parameterTitle, sessionName, sessionsText, shareText, SIDES, signedText, subjectLine, symmetryText, toggledLeftOut, trialStatusText, walksMayBeLeftOut,
} from "./reportData";

export function SessionReport({ session }: { session: SessionRecord }) {
  const [params, setParam] = useUrlFilter();
  const compareTo = Number(params.get("compare")) || null;
  const report = useQuery({
    queryKey: queryKeys.sessionReport(session.id, compareTo),
    queryFn: async () => unwrap(await api.GET("/api/v1/sessions/{session_id}/report", {
      params: { path: { session_id: session.id }, query: { compare_to: compareTo ?? undefined } } })),
    retry: false,
  });
  const others = useQuery({
    queryKey: queryKeys.sessionList(session.subject_id, {}),
    queryFn: async () => unwrap(await api.GET("/api/v1/sessions", { params: { query: { subject_id: session.subject_id, limit: 200 } } })),
  });
  const choices = compareChoices(others.data?.items ?? [], session.id);
  const problem = report.error ? asProblem(report.error) : null;
  const pdf = `${API_BASE}/sessions/${session.id}/report.pdf${compareTo ? `?compare_to=${compareTo}` : ""}`;
  return (
    <section aria-label="Gait report" className="session-report">
      <div className="rig-head">
        <h2>Gait report</h2>
        <div className="rig-actions">
          <Select label="Compare with…" name="compare" value={compareTo ? String(compareTo) : ""} onChange={(v) => setParam("compare", v)}
                  options={[{ value: "", label: choices.length ? "none: this session alone" : "the subject has no other session" }, ...choices]} />
          {report.data && <a className="button" href={pdf} download>Download PDF</a>}
        </div>
      </div>
      <ReferenceMembership session={session} />
      {problem?.type === "report-not-ready" && problem.session_id === session.id && <NotReady sessionId={session.id} toProcess={(problem.to_process as number[] | undefined) ?? []} />}
      {problem?.type === "report-not-ready" && problem.session_id !== session.id && (
        <p className="notice" data-testid="compare-not-ready">The session of {choices.find((c) => c.value === String(compareTo))?.label ?? "the chosen date"} has
          no gait report yet to compare with: process its walks with “Joint angles” ticked first, or choose another session.</p>
      )}
      {problem && problem.type !== "report-not-ready" && <ProblemAlert error={report.error} action="Loading the gait report" />}
      {report.isPending && <p className="loading">Loading the gait report…</p>}
      {report.data && <ReportBody report={report.data} />}
    </section>
  );
}

/**
 * A session with no walk to report on: what to process first, naming the trials (the page lists them with
 * their links), or that it needs a walk; where its processed walks were all left out, a button puts them back.
 */
function NotReady({ sessionId, toProcess }: { sessionId: number; toProcess: number[] }) {
  const queryClient = useQueryClient();
  const trials = useQuery({
    queryKey: queryKeys.trialList(sessionId, {}),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials", { params: { query: { session_id: sessionId, limit: 200 } } })),
  });
  const putBack = useMutation({
    mutationFn: async () => unwrap(await api.PUT("/api/v1/sessions/{session_id}/report/left-out", {
      params: { path: { session_id: sessionId } }, body: { trial_ids: [] } })),
    onSuccess: () => void queryClient.invalidateQueries({ queryKey: queryKeys.sessionReports() }),
  });
  const items = trials.data?.items ?? [];
  const named = items.filter((t) => toProcess.includes(t.id)).map((t) => `“${t.name || `${t.kind} trial`}”`);
  return (
    <div className="notice" data-testid="report-not-ready">
      <strong>No gait report yet. </strong>
      {toProcess.length > 0
        ? <>The report needs a walk with joint angles: process {named.length > 0 ? named.join(", ") : (toProcess.length === 1 ? "the walking trial" : "the walking trials")} first,
            with “Joint angles” ticked, from {toProcess.length === 1 ? "its" : "their"} page in the list of trials below (the subject needs a height and a mass).</>
        : walksMayBeLeftOut(items, toProcess)
          ? <>The report needs a walk with joint angles: either this session’s walks are all left out of the report, or none has a complete gait cycle.{" "}
              <button type="button" className="secondary" disabled={putBack.isPending} onClick={() => putBack.mutate()}>Put every walk back into the report</button></>
          : <>The report needs a walk with joint angles, and this session has none to report on: add a walking trial (kind “dynamic”) below
              and process it with “Joint angles” ticked.</>}
      <ProblemAlert error={putBack.error} action="Putting the walks back" />
    </div>
  );
}

/** A lab manager adds the session to the lab's reference group or takes it out; the others read whether it is in. */
function ReferenceMembership({ session }: { session: SessionRecord }) {
  const { me } = useAuth();
  const queryClient = useQueryClient();
  const change = useMutation({
    mutationFn: async (inGroup: boolean) => unwrap(await api.PUT("/api/v1/sessions/{session_id}/reference", {
      params: { path: { session_id: session.id } }, body: { in_reference_group: inGroup } })),
    onSuccess: (data) => {
      queryClient.setQueryData(queryKeys.session(session.id), data);
      void queryClient.invalidateQueries({ queryKey: queryKeys.sessionReports() });
    },
  });
  const inGroup = session.in_reference_group;
  return (
    <div className="reference-membership">
      <p className="muted" data-testid="reference-membership">
        {inGroup ? "This session is one of the lab’s reference group: its cycles make the reference band of every report of the lab."
                 : "This session is not one of the lab’s reference group."}
      </p>
      {isManager(me) && (
        <button type="button" className="secondary" disabled={change.isPending} onClick={() => change.mutate(!inGroup)}>
          {inGroup ? "Take this session out of the reference group" : "Add this session to the lab’s reference group"}
        </button>
      )}
      <ProblemAlert error={change.error} action="Changing the reference group" />
    </div>
  );
}

function ReportBody({ report }: { report: Report }) {
  const { subject, session, comparison } = report;
  const otherName = comparison ? sessionName(comparison.other.session) : null;
  const otherDate = comparison?.other.session.date ?? null;
  return (
    <>
      <p className="muted" data-testid="report-subject">
        {subjectLine(subject)} · session of {session.date}
        {session.condition ? ` · ${session.condition}` : ""}
        {session.assistive_device ? ` · assistive device: ${session.assistive_device}` : ""}
        {session.notes ? ` · ${session.notes}` : ""}
      </p>
      {report.notes.length > 0 && <ul className="muted report-notes">{report.notes.map((n) => <li key={n}>{n}</li>)}</ul>}
      <Parameters report={report} />
      {comparison && <Differences report={report} otherName={otherName!} />}
      <h3>Joint angles over the gait cycle</h3>
      <p className="muted" data-testid="reference-group">
        Each side’s mean over its cycles with a band of ± 1 SD{otherName ? `; dashed: the session of ${otherName}` : ""}.{" "}
        {report.reference_group.exists
          ? `Grey: the lab’s reference band, mean ± 1 SD of its reference group (${sessionsText(report.reference_group.sessions)} of ${report.reference_group.subjects} ${report.reference_group.subjects === 1 ? "subject" : "subjects"}, ${cyclesText(report.reference_group.cycles)}${report.reference_group.includes_this_session ? ", this session among them" : ""}); the pelvis’s band is drawn a side, tinted by side, as its right and left cycles are one signal cut at each side’s heel strikes.`
          : "No reference group yet: a lab manager adds sessions of typical walking to the lab’s reference group, and their band is drawn here."}
      </p>
      <div className="plots report-curves">
        {orderedCurves(report.curves).map((curve) => (
          <CurvePlot key={curve.coordinate} curve={curve} other={matchingCurve(comparison?.other.curves, curve.coordinate)} otherName={otherDate} />
        ))}
      </div>
      <Trials report={report} />
      <Quality report={report} />
    </>
  );
}

function Parameters({ report }: { report: Report }) {
  return (
    <div className="table-scroll">
      <table aria-label="Gait parameters" className="card-table">
        <caption>Gait parameters (mean ± SD over the cycles of the trials used; n: cycles, or steps for the step length)</caption>
        <thead><tr><th>Parameter</th><th>Right</th><th>Left</th><th>Symmetry index</th></tr></thead>
        <tbody>
          {report.parameters.map((row) => (
            <tr key={row.name}>
              <td>{parameterTitle(row)}</td>
              <td>{statText(row.right, digitsOf(row.unit))}</td><td>{statText(row.left, digitsOf(row.unit))}</td>
              <td>{symmetryText(row)}</td>
            </tr>
          ))}
        </tbody>
      </table>
      <p className="muted table-note">Symmetry index: 100 × (right − left) / mean of right and left; 0 % is symmetric, positive where the right side’s figure is larger.</p>
    </div>
  );
}

function Differences({ report, otherName }: { report: Report; otherName: string }) {
  const comparison = report.comparison!;
  const rows = differenceRows(comparison.differences, report.parameters);
  return (
    <div className="table-scroll">
      <table aria-label="Differences between the sessions" className="card-table">
        <caption>Change since the session of {otherName}: this session minus that one</caption>
        <thead><tr><th>Parameter</th><th>Side</th><th>This session</th><th>{otherName}</th><th>Difference</th><th>Against what the measurement resolves</th></tr></thead>
        <tbody>
          {rows.flatMap((row) => SIDES.filter((side) => row.sides[side]).map((side) => {
            const d = row.sides[side]!;
            const digits = digitsOf(row.unit);
            return (
              <tr key={`${row.name}-${side}`} className={d.exceeds_mdc ? "beyond-mdc" : undefined}>
                <td>{row.title}</td><td>{side}</td>
                <td>{d.this === null ? "—" : d.this.toFixed(digits)}</td><td>{d.other === null ? "—" : d.other.toFixed(digits)}</td>
                <td>{signedText(d.difference, digits)}</td><td>{mdcVerdict(d)}</td>
              </tr>
            );
          }))}
        </tbody>
      </table>
      <p className="muted table-note" data-testid="mdc-note">{comparison.mdc_note}</p>
    </div>
  );
}

/** One coordinate's chart; the other visit's means (dashed) named in the legend by its date (`otherName`). */
function CurvePlot({ curve, other, otherName }: { curve: CurveSet; other: CurveSet | null; otherName: string | null }) {
  const title = curveTitle(curve);
  // The other visit's means add a row or two to the legend under the plot.
  const option = useMemo<ChartOption>(() => cycleChartOption(curveSeries(curve, other, otherName), { top: 16, bottom: other ? 104 : 72 }), [curve, other, otherName]);
  return (
    <figure className="plot">
      <h4 className="plot-title">{title}</h4>
      <EChart option={option} label={`${title} over the gait cycle`} className={`chart chart-cycle${other ? " chart-cycle-compared" : ""}`} />
    </figure>
  );
}

/** The session's trials and their part in the report; a walk can be left out (and put back), not the last one used. */
function Trials({ report }: { report: Report }) {
  const queryClient = useQueryClient();
  const leave = useMutation({
    mutationFn: async (trialIds: number[]) => unwrap(await api.PUT("/api/v1/sessions/{session_id}/report/left-out", {
      params: { path: { session_id: report.session.id } }, body: { trial_ids: trialIds } })),
    onSuccess: () => void queryClient.invalidateQueries({ queryKey: queryKeys.sessionReports() }),
  });
  return (
    <div className="table-scroll">
      <table aria-label="Trials of the report" className="card-table text-table">
        <caption>Trials of the report</caption>
        <thead><tr><th>Trial</th><th>Part in the report</th><th>Cycles (right, left)</th><th></th></tr></thead>
        <tbody>
          {report.trials.map((trial) => {
            const next = toggledLeftOut(report.trials, trial.id);
            return (
              <tr key={trial.id}>
                <td>{trial.name || `${trial.kind} trial`}<div className="muted">{trial.kind}</div></td>
                <td>{trialStatusText(trial.status)}{trial.reason && trial.status !== "static" && <div className="muted">{trial.reason}</div>}</td>
                <td>{trial.status === "used" ? `${trial.cycles.right ?? 0}, ${trial.cycles.left ?? 0}` : "—"}</td>
                <td>{canLeaveOut(trial) && (
                  <button type="button" className="secondary" disabled={leave.isPending || next === null} onClick={() => next && leave.mutate(next)}
                          title={next === null ? "The report needs at least one walk." : undefined}>
                    {trial.left_out ? "Put back" : "Leave out"}
                  </button>
                )}</td>
              </tr>
            );
          })}
        </tbody>
      </table>
      <ProblemAlert error={leave.error} action="Changing the trials used" />
    </div>
  );
}

function Quality({ report }: { report: Report }) {
  const names = new Map(report.trials.map((t) => [t.id, t.name || `${t.kind} trial`]));
  return (
    <div className="table-scroll">
      <table aria-label="Data quality" className="card-table text-table">
        <caption>Data quality of the trials used</caption>
        <thead>
          <tr><th>Trial</th><th>Markers</th><th>Reconstructed</th><th>Outside the calibrated volume</th><th>IK residuals, mean / largest (mm)</th>
              <th>Calibration</th><th>Expected angle error</th></tr>
        </thead>
        <tbody>
          {report.quality.map((q) => (
            <tr key={q.trial_id}>
              <td>{names.get(q.trial_id) ?? "—"}{q.simulated && <span className="badge">SIMULATED</span>}</td>
              <td>{q.marker_set ? q.marker_set.kind : "—"}<div className="muted">{q.scaling_description}</div></td>
              <td>{shareText(q.reconstructed_share)}</td>
              <td>{shareText(q.share_uncovered)}</td>
              <td>{q.ik_residual_mean_mm?.toFixed(1) ?? "—"} / {q.ik_residual_max_mm?.toFixed(1) ?? "—"}</td>
              <td>{calibrationMethodLabel(q.calibration.method)}
                {q.calibration.reprojection_rms_px !== null && <div className="muted">reprojection {q.calibration.reprojection_rms_px.toFixed(2)} px</div>}
                {q.calibration.held_out_error_mm !== null && <div className="muted">held-out wand {q.calibration.held_out_error_mm.toFixed(1)} mm</div>}
              </td>
              <td>{q.expected_angle_error ? <>{q.expected_angle_error.mean_rmse_deg.toFixed(1)}° mean RMSE<div className="muted">{q.expected_angle_error.source}</div></> : "—"}</td>
            </tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}
