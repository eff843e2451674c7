/**
 * A trial's joint kinematics (issue 13's `GET /trials/{id}/kinematics`): joint angles over time, the
 * normalised gait cycle per side (mean ± 1 SD, left and right, the ground truth dashed when there is one),
 * spatiotemporal figures, per-coordinate ranges, RMSE and the expected error of each angle (from the benchmark,
 * its source named), warnings about the static pose and what its check measured (`StaticCheck`), IK residuals,
 * and the exports. Pelvis rotation is shown relative to the walking direction (its mean heading over the
 * trial), not to the lab's axes.
 */
import { useQuery } from "@tanstack/react-query";
import { useMemo, useState } from "react";
import { Link } from "react-router-dom";
import { API_BASE, api, unwrap } from "../../api/client";
import { asProblem } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import type { KinematicsDocument, SideCurves, SideSpatiotemporal } from "../../api/types";
import { EChart, type ChartOption } from "../../components/charts/EChart";
import { TimePlot } from "../../components/charts/TimePlot";
import { createFrameStore } from "../../components/frameStore";
import { ProblemAlert } from "../../components/ProblemAlert";
import { usePageTitle } from "../../components/pageTitle";
import { TrialCrumbs } from "../../components/TrialCrumbs";
import { bandSeries, cycleChartOption, meanSeries } from "../../components/charts/cycleBands";
import { statText } from "../../components/figures";
import { StaticCheck } from "./StaticCheck";
import { coordinateLabel, cycleCount, expectedErrorSource, expectedErrorText, HEADING_COORDINATE, headingOffsetDeg, headingText, noCycleSentence, parameterLabel, relativeDeg } from "./kinematicsData";

const SIDE_COLORS = { right: "#1f77b4", left: "#d62728" };
const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];

export function KinematicsPage({ id: trialId }: { id: number }) {
  const kinematics = useQuery({
    queryKey: queryKeys.kinematics(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/kinematics", { params: { path: { trial_id: trialId } } })),
    retry: false,
  });
  const trial = useQuery({
    queryKey: queryKeys.trial(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}", { params: { path: { trial_id: trialId } } })),
  });
  // Not a failure but a trial processed without joint angles (or not yet): what to do, not a problem alert.
  const refusal = kinematics.error ? asProblem(kinematics.error).type : null;
  const notYet = refusal === "result-not-produced" || refusal === "not-processed";
  usePageTitle(trial.data && `Joint kinematics · ${trial.data.name || `trial ${trialId}`} · subject ${trial.data.subject_code}`);
  return (
    <section>
      <TrialCrumbs trial={trial.data} />
      <h1>Joint kinematics{kinematics.data?.simulated ? <span className="badge">SIMULATED</span> : null}</h1>
      {notYet
        ? <p className="notice" role="status" data-testid="no-kinematics">No joint angles for this trial yet: on <Link to={`/trials/${trialId}`}>the trial’s page</Link>, process it {refusal === "not-processed" ? "" : "again "}with “Joint angles” ticked (the subject needs a height and a mass). <Link to={`/trials/${trialId}/review`}>Open the review</Link></p>
        : <ProblemAlert error={kinematics.error} action="Loading the kinematics" />}
      {!kinematics.data && !kinematics.error && <p className="loading">Loading the kinematics…</p>}
      {kinematics.data && <Kinematics trialId={trialId} doc={kinematics.data} />}
    </section>
  );
}

/**
 * The document with pelvis rotation relative to the walking direction: the estimate's mean heading taken off
 * its angles, cycle curves (and the ground truth's, so the two stay comparable) and range. RMSE is unchanged.
 */
function relativeToWalk(doc: KinematicsDocument): { doc: KinematicsDocument; headingDeg: number | null } {
  const angles = doc.angles_deg[HEADING_COORDINATE];
  const headingDeg = angles ? headingOffsetDeg(angles) : null;
  if (headingDeg === null) return { doc, headingDeg };
  const shift = (values: (number | null)[]) => values.map((v) => relativeDeg(v, headingDeg));
  const shiftCurve = <C extends { mean_deg: (number | null)[] } | null | undefined>(curve: C): C =>
    (curve ? { ...curve, mean_deg: shift(curve.mean_deg) } : curve);
  const curves = doc.gait.curves[HEADING_COORDINATE];
  const coordinate = doc.coordinates[HEADING_COORDINATE];
  return {
    headingDeg,
    doc: {
      ...doc,
      angles_deg: { ...doc.angles_deg, [HEADING_COORDINATE]: shift(angles) as number[] },
      gait: curves ? { ...doc.gait, curves: { ...doc.gait.curves, [HEADING_COORDINATE]: {
        ...curves, right: shiftCurve(curves.right), left: shiftCurve(curves.left),
        ground_truth: curves.ground_truth && { ...curves.ground_truth, right: shiftCurve(curves.ground_truth.right), left: shiftCurve(curves.ground_truth.left) },
      } } } : doc.gait,
      coordinates: coordinate ? { ...doc.coordinates, [HEADING_COORDINATE]: {
        ...coordinate, range_deg: [coordinate.range_deg[0] - headingDeg, coordinate.range_deg[1] - headingDeg] } } : doc.coordinates,
    },
  };
}

function Kinematics({ trialId, doc: labDoc }: { trialId: number; doc: KinematicsDocument }) {
  const { doc, headingDeg } = useMemo(() => relativeToWalk(labDoc), [labDoc]);
  const names = Object.keys(doc.angles_deg);
  const [chosen, setChosen] = useState<string[]>(() => names.filter((n) => /^(hip_flexion|knee_angle|ankle_angle)_r$/.test(n)).slice(0, 3));
  const [frames] = useState(() => createFrameStore(0));
  const frameRate = doc.frame_rate;
  const lines = useMemo(() => chosen.map((name, i) => ({ name: coordinateLabel(name), values: doc.angles_deg[name], color: PALETTE[i % PALETTE.length] })), [chosen, doc]);
  const { gait, static: pose } = doc;
  const cycles = cycleCount(gait.curves);
  return (
    <>
      <p className="muted">
        {doc.frames} frames at {frameRate.toFixed(0)} Hz · IK {doc.ik_seconds.toFixed(1)} s
        {` · ${pose.description}`}
        {pose.source === "standing-window" ? ` (${pose.start_s.toFixed(2)}–${pose.end_s.toFixed(2)} s)` : ""}
        {pose.expected_error ? ` · expected error of this scaling against a static trial: ${pose.expected_error.mean_rmse_deg.toFixed(1)}° mean RMSE, mostly constant offsets (measured on a SIMULATED walk)` : ""}
        {doc.mean_rmse_deg !== null ? ` · mean RMSE against the ground truth ${doc.mean_rmse_deg.toFixed(1)}°` : ""}
      </p>
      {(doc.warnings ?? []).map((warning) => (
        <p key={`${warning.type}-${warning.coordinate ?? warning.marker}`} role="alert" className="problem" data-testid="static-warning">{warning.detail}</p>
      ))}
      <StaticCheck doc={doc} />
      {headingDeg !== null && (
        <p className="muted" data-testid="heading-note">
          {headingText(doc.heading)}Pelvis rotation is shown relative to the walking direction: the pelvis’s remaining mean heading over the trial ({headingDeg.toFixed(0)}°) is taken off.
        </p>
      )}
      <h2>Normalised gait cycle</h2>
      {cycles > 0 && <p className="muted">Each side’s mean over its cycles (heel strike to heel strike) with a band of ± 1 SD.</p>}
      {!gait.walking && <p className="muted">{gait.note ?? "Not a walk: no gait cycles."}</p>}
      {gait.walking && cycles === 0 && <p className="muted" data-testid="no-cycle">{noCycleSentence(gait.events)}</p>}
      {cycles > 0 && (
        <div className="plots">
          {Object.entries(gait.curves).map(([name, sides]) => <CyclePlot key={name} name={name} sides={sides} truth={sides.ground_truth ?? null} />)}
        </div>
      )}
      {gait.spatiotemporal && <Spatiotemporal figures={gait.spatiotemporal} />}
      <h2>Joint angles over time</h2>
      <fieldset className="marker-picker">
        <legend>Coordinates (up to 6)</legend>
        {names.map((name) => (
          <label key={name} className={chosen.includes(name) ? "chip chip-on" : "chip"}>
            <input type="checkbox" checked={chosen.includes(name)} disabled={!chosen.includes(name) && chosen.length >= 6}
                   onChange={() => setChosen(chosen.includes(name) ? chosen.filter((c) => c !== name) : [...chosen, name])} /> {coordinateLabel(name)}
          </label>
        ))}
      </fieldset>
      {lines.length > 0 && <TimePlot title="Joint angles" unit="°" lines={lines} time_s={doc.time_s} frameRate={frameRate} frames={frames} onSeek={frames.set} />}
      <div className="report-row">
        <CoordinateTable doc={doc} />
        <Residuals doc={doc} />
      </div>
      <h2>Export</h2>
      <div className="exports">
        <a className="button" href={`${API_BASE}/trials/${trialId}/kinematics/ik.mot`} download>Motion (OpenSim .mot, degrees)</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/kinematics/ik.trc`} download>Markers IK solved (.trc, mm)</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/kinematics/scaled.osim`} download>Scaled model (.osim)</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/kinematics/gait.json`} download={`trial-${trialId}-gait.json`}>Gait report JSON</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/kinematics`} download={`trial-${trialId}-kinematics.json`}>Kinematics JSON</a>
      </div>
    </>
  );
}

function CyclePlot({ name, sides, truth }: { name: string; sides: SideCurves; truth: SideCurves | null }) {
  const option = useMemo<ChartOption>(() => {
    const series: object[] = [];
    for (const side of ["right", "left"] as const) {
      const curve = sides[side];
      if (curve) series.push(...bandSeries(`${side} (${curve.cycles} cycles)`, curve, { color: SIDE_COLORS[side] }));
      const reference = truth?.[side];
      if (reference) series.push(meanSeries(`${side}, ground truth`, reference, { color: SIDE_COLORS[side], meanLine: { type: "dashed", width: 1.5 } }));
    }
    return cycleChartOption(series, { top: 32, bottom: 72 });
  }, [sides, truth]);
  return (
    <figure className="plot">
      <h3 className="plot-title">{coordinateLabel(name)}</h3>
      <EChart option={option} label={`${coordinateLabel(name)} over the gait cycle`} className="chart chart-cycle" />
      {truth && <figcaption>Dashed: the ground truth’s mean cycle.</figcaption>}
    </figure>
  );
}

function Spatiotemporal({ figures }: { figures: NonNullable<KinematicsDocument["gait"]["spatiotemporal"]> }) {
  const keys = Array.from(new Set([...Object.keys(figures.right), ...Object.keys(figures.left)])) as (keyof SideSpatiotemporal)[];
  return (
    <table aria-label="Spatiotemporal parameters" className="card-table">
      <caption>Spatiotemporal parameters (mean ± SD over the cycles)</caption>
      <thead><tr><th>Parameter</th><th>Right</th><th>Left</th></tr></thead>
      <tbody>
        {keys.map((key) => (
          <tr key={key}><td>{parameterLabel(key)}</td><td>{statText(figures.right[key], key === "cycles" ? 0 : 2)}</td><td>{statText(figures.left[key], key === "cycles" ? 0 : 2)}</td></tr>
        ))}
      </tbody>
    </table>
  );
}

/** Range per coordinate, and RMSE only when the trial has a reference to compare with (else a column of dashes). */
function CoordinateTable({ doc }: { doc: KinematicsDocument }) {
  const rows = Object.entries(doc.coordinates);
  const hasReference = rows.some(([, c]) => c.rmse_deg !== null);
  return (
    <div className="table-scroll">
      <table aria-label="Coordinates" className="card-table">
        <caption>{hasReference ? "Range of motion and RMSE against the ground truth (degrees)" : "Range of motion (degrees); no ground truth to compare with"}, and the expected error of each angle</caption>
        <thead><tr><th>Coordinate</th><th>Min</th><th>Max</th>{hasReference && <th>RMSE</th>}<th>Expected error (RMSE / offset)</th></tr></thead>
        <tbody>
          {rows.map(([name, c]) => (
            <tr key={name}><td>{coordinateLabel(name)}</td><td>{c.range_deg[0].toFixed(1)}</td><td>{c.range_deg[1].toFixed(1)}</td>
              {hasReference && <td>{c.rmse_deg === null ? "—" : c.rmse_deg.toFixed(1)}</td>}
              <td title={doc.expected_error?.per_coordinate[name]?.recording}>{expectedErrorText(doc.expected_error, name)}</td></tr>
          ))}
        </tbody>
      </table>
      <p className="muted" data-testid="expected-error-source">{expectedErrorSource(doc.expected_error)}</p>
    </div>
  );
}

function Residuals({ doc }: { doc: KinematicsDocument }) {
  const residuals = doc.ik_residuals_mm;
  return (
    <div className="table-scroll">
      <table aria-label="IK residuals" className="card-table">
        <caption>Inverse-kinematics marker residuals (mm): mean {residuals.mean?.toFixed(1) ?? "—"}, largest {residuals.max?.toFixed(1) ?? "—"}</caption>
        <thead><tr><th>Marker</th><th>Mean</th><th>RMS</th><th>Max</th></tr></thead>
        <tbody>
          {Object.entries(residuals.per_marker).sort(([, a], [, b]) => b.rms - a.rms).map(([name, r]) => (
            <tr key={name}><td>{name}</td><td>{r.mean.toFixed(1)}</td><td>{r.rms.toFixed(1)}</td><td>{r.max.toFixed(1)}</td></tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}
