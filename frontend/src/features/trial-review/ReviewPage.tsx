/**
 * Trial review, side by side: the viser 3D view and the chosen camera's video with the projected markers
 * (either one the larger, swapped and enlarged with the buttons above them), a chart for every selected
 * marker (up to `MAX_CHARTS`, the rest named) and of the triangulation quality, the error report and the exports. The
 * frame, camera, selected markers and speed live in the URL; the page drives the 3D view to the same frame,
 * and a marker clicked in the 3D view becomes selected here too. Where the results come from different jobs
 * (a later job ran other stages or another method), a notice names each one's job.
 */
import { useQuery } from "@tanstack/react-query";
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { Link, useSearchParams } from "react-router-dom";
import { API_BASE, api, request, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import type { Trial, TrialReportDocument } from "../../api/types";
import { TimePlot } from "../../components/charts/TimePlot";
import { createFrameStore, useFrame, type FrameStore } from "../../components/frameStore";
import { usePageTitle } from "../../components/pageTitle";
import { ProblemAlert } from "../../components/ProblemAlert";
import { TrialCrumbs } from "../../components/TrialCrumbs";
import { ErrorReport } from "./ErrorReport";
import { coverageNote } from "./calibrationCoverage";
import { KIND_LABELS, markerSetOf } from "./markerSet";
import { decodeMarkers, type MarkerColumns } from "./markerColumns";
import { frameQuality, markerSeries } from "./plotData";
import { resultJobsNote } from "./resultJobs";
import { syncLine } from "../../api/syncWords";
import { chartChoice, markerGroups } from "./reviewLayout";
import type { CameraModel } from "./projection";
import { formatReviewState, SPEEDS, toggleMarker, URL_DELAY_MS, validateReviewState, type ReviewLimits, type ReviewState } from "./urlState";
import { VideoOverlay } from "./VideoOverlay";

const AXIS_COLORS = { x: "#d62728", y: "#2ca02c", z: "#1f77b4" };
const VIEW_NAMES = { viewer: "3D view", video: "video" } as const;

export function ReviewPage({ id: trialId }: { id: number }) {
  const trial = useQuery({
    queryKey: queryKeys.trial(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}", { params: { path: { trial_id: trialId } } })),
  });
  const markers = useQuery({
    queryKey: queryKeys.markers(trialId),
    queryFn: async () => decodeMarkers(await (await request(`/trials/${trialId}/markers?format=f32`)).arrayBuffer()),
  });
  const report = useQuery({
    queryKey: queryKeys.report(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/report", { params: { path: { trial_id: trialId } } })),
  });
  const results = useQuery({
    queryKey: queryKeys.results(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/results", { params: { path: { trial_id: trialId } } })),
  });
  const calibrationId = trial.data?.calibration_id;
  const calibration = useQuery({
    queryKey: queryKeys.calibration(calibrationId),
    enabled: calibrationId !== undefined,
    queryFn: async () => unwrap(await api.GET("/api/v1/calibrations/{calibration_id}", { params: { path: { calibration_id: calibrationId! } } })),
  });
  const inputs = useQuery({
    queryKey: queryKeys.trialInputs(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/inputs", { params: { path: { trial_id: trialId } } })),
  });
  usePageTitle(`Review · ${trial.data?.name || `trial ${trialId}`}`);
  const error = trial.error ?? markers.error;
  if (error) {
    return (
      <section>
        <h1>Review of trial {trialId}</h1>
        <ProblemAlert error={error} action="Loading the results" />
        <p><Link to={`/trials/${trialId}`}>Back to the trial’s inputs and processing</Link></p>
      </section>
    );
  }
  if (!trial.data || !markers.data || !calibration.data) return <p className="loading">Loading the results…</p>;
  return (
    <Review trialId={trialId} title={trial.data.name || `Trial ${trialId}`} trial={trial.data}
            markers={markers.data} report={report.data ?? null} reportError={report.error}
            resultJobs={resultJobsNote(results.data?.result_jobs)}
            syncNote={results.data?.synchronisation ? syncLine(results.data.synchronisation) : null}
            cameras={calibration.data.cameras as CameraModel[]} videoCameras={inputs.data?.videos.map((v) => v.camera) ?? []} />
  );
}

interface ReviewProps {
  trialId: number;
  title: string;
  trial: Trial;
  markers: MarkerColumns;
  report: TrialReportDocument | null;
  reportError: unknown;
  /** Which job each result comes from, where they differ (``resultJobsNote``). */
  resultJobs: string | null;
  /** How the cameras were synchronised, when they were (``syncLine``). */
  syncNote: string | null;
  cameras: CameraModel[];
  videoCameras: string[];
}

type ViewState = Omit<ReviewState, "frame">;

function Review({ trialId, title, trial, markers, report, reportError, resultJobs, syncNote, cameras, videoCameras }: ReviewProps) {
  const frameCount = markers.frameCount;
  const [params, setParams] = useSearchParams();
  const limits = useMemo<ReviewLimits>(() => ({ frameCount, markerNames: markers.names, cameraNames: cameras.map((c) => c.name) }),
                                       [frameCount, markers.names, cameras]);
  const [initial] = useState(() => validateReviewState(params, limits));
  const [notes, setNotes] = useState<string[]>(initial.notes);
  // The frame lives in a store (a step re-renders only what shows it); the camera, selection and speed in
  // state. Both change at once here and the URL follows (the frame's part debounced); a URL changed from
  // outside (back, a pasted link) is read back.
  const [frames] = useState(() => createFrameStore(initial.state.frame));
  const [view, setLocalView] = useState<ViewState>(() => withoutFrame(initial.state));
  const viewRef = useRef(view);
  const written = useRef(new Set<string>());
  const urlTimer = useRef<number | undefined>(undefined);
  // react-router gives a new setParams with every address, so the write goes through a ref: a writeUrl that
  // changed with it would re-run the frame subscription below, whose clean-up cancelled a step's pending
  // write when the step came between the previous write and its re-render (the address then kept the frame
  // before the last).
  const setParamsRef = useRef(setParams);
  useEffect(() => {
    setParamsRef.current = setParams;
  }, [setParams]);
  const writeUrl = useCallback((delayMs: number) => {
    window.clearTimeout(urlTimer.current);
    urlTimer.current = window.setTimeout(() => {
      const search = formatReviewState({ ...viewRef.current, frame: frames.get() });
      if (written.current.size > 500) written.current.clear();
      written.current.add(search);
      setParamsRef.current(search, { replace: true });
    }, delayMs);
  }, [frames]);
  const setView = useCallback((next: ViewState) => {
    viewRef.current = next;
    setLocalView(next);
    writeUrl(0);
  }, [writeUrl]);
  useEffect(() => {
    const unsubscribe = frames.subscribe(() => writeUrl(URL_DELAY_MS));
    return () => {
      unsubscribe();
      window.clearTimeout(urlTimer.current);
    };
  }, [frames, writeUrl]);
  const search = params.toString();
  useEffect(() => {
    if (written.current.has(search)) return;
    const checked = validateReviewState(search, limits);
    viewRef.current = withoutFrame(checked.state);
    setLocalView(viewRef.current);
    frames.set(checked.state.frame);
    if (checked.notes.length > 0) {
      setNotes(checked.notes);
      // The link's bad parts are dropped from the address too, so that it shows what the page shows.
      writeUrl(0);
    }
  }, [search, limits, frames, writeUrl]);
  const [enlarged, setEnlarged] = useState(false);
  const [main, setMain] = useState<keyof typeof VIEW_NAMES>("viewer");
  const [playing, setPlaying] = useState(false);
  const camera = cameras.find((c) => c.name === view.camera) ?? cameras[0];

  useEffect(() => {
    if (!playing) return;
    let last = performance.now();
    let carry = 0;
    const timer = window.setInterval(() => {
      const now = performance.now();
      carry += ((now - last) / 1000) * markers.frameRate * viewRef.current.speed;
      last = now;
      const step = Math.floor(carry);
      if (step < 1) return;
      carry -= step;
      const next = frames.get() + step;
      if (next >= frameCount) setPlaying(false);
      frames.set(Math.min(next, frameCount - 1));
    }, 66);
    return () => window.clearInterval(timer);
  }, [playing, markers.frameRate, frameCount, frames]);

  useViewerSync(trialId, frames, view.markers);
  useViewerPicks(trialId, useCallback((selected: string[]) => setView({ ...viewRef.current, markers: selected }), [setView]));

  const seek = useCallback((frame: number) => frames.set(Math.min(Math.max(frame, 0), frameCount - 1)), [frames, frameCount]);
  const onKey = (event: React.KeyboardEvent) => {
    const target = event.target as HTMLElement;
    if (["INPUT", "SELECT", "TEXTAREA", "BUTTON"].includes(target.tagName) && target.getAttribute("type") !== "range") return;
    if (event.key === " ") {
      event.preventDefault();
      setPlaying((p) => !p);
    }
  };
  const charts = chartChoice(view.markers);
  const qualityKey = view.markers.join(",");
  const quality = useMemo(() => {
    const q = frameQuality(markers, qualityKey ? qualityKey.split(",") : []);
    return q && { rayLines: [{ name: "mean", values: q.rayCount, color: "#6a3d9a" }],
                  distanceLines: [{ name: "largest", values: q.maxRayDistanceMm, color: "#b15928" }] };
  }, [markers, qualityKey]);
  // Stable, so that the error report (a memo) is not redrawn when the frame changes.
  const select = useCallback((label: string) => setView(withoutFrame(toggleMarker({ ...viewRef.current, frame: 0 }, label))), [setView]);
  const markerSet = markerSetOf(report?.marker_set, markers.names, markers.metadata);
  const groups = useMemo(() => markerGroups(markers.names, report?.marker_set?.sources), [markers.names, report?.marker_set?.sources]);
  const coverage = coverageNote(report?.calibration_coverage);
  const scope = view.markers.length ? "selected markers" : "all markers";
  return (
    <section className="review" onKeyDown={onKey}>
      <TrialCrumbs trial={trial} />
      <h1>Review: {title}{report?.simulated || markers.metadata?.simulated ? <span className="badge">SIMULATED</span> : null}
        <span className={`badge badge-${markerSet.kind}`} data-testid="marker-set">{KIND_LABELS[markerSet.kind]}</span></h1>
      <p className="marker-set-reason" data-testid="marker-set-reason">
        <strong>{KIND_LABELS[markerSet.kind]}</strong> · detector {markerSet.detector}
        {markerSet.augmenter ? ` · augmenter ${markerSet.augmenter.name} (SHA-256 ${markerSet.augmenter.sha256.slice(0, 12)}…)` : ""} — {markerSet.reason}
      </p>
      {resultJobs && <div className="notice" data-testid="result-jobs">{resultJobs}</div>}
      {syncNote && <p className="muted" data-testid="sync-line">{syncNote}</p>}
      {coverage && (
        <div className="notice" data-testid="calibration-coverage" title={report?.calibration_coverage?.definition}>
          {coverage.text}
          {coverage.markers.length > 0 && (
            <ul>{coverage.markers.map((m) => (
              <li key={m.name}>{m.name}: {(100 * m.share).toFixed(1)} % of its points{m.frames ? ` (${m.frames})` : ""}</li>
            ))}</ul>
          )}
        </div>
      )}
      {notes.length > 0 && (
        <div role="alert" className="notice" data-testid="url-notes">
          <strong>Parts of this link were left out:</strong>
          <ul>{notes.map((n) => <li key={n}>{n}</li>)}</ul>
          <button type="button" className="link" onClick={() => setNotes([])}>Dismiss</button>
        </div>
      )}
      <div className="controls" role="group" aria-label="Playback">
        <button type="button" onClick={() => setPlaying(!playing)} aria-pressed={playing}>{playing ? "Pause" : "Play"}</button>
        <button type="button" onClick={() => seek(frames.get() - 1)} aria-label="Previous frame">◀</button>
        <button type="button" onClick={() => seek(frames.get() + 1)} aria-label="Next frame">▶</button>
        <FrameSlider frames={frames} frameCount={frameCount} time_s={markers.time_s} frameRate={markers.frameRate} onSeek={seek} />
        <label htmlFor="speed">Speed</label>
        <select id="speed" value={view.speed} onChange={(e) => setView({ ...view, speed: Number(e.target.value) })}>
          {SPEEDS.map((s) => <option key={s} value={s}>{s}×</option>)}
        </select>
        <label htmlFor="camera">Camera</label>
        <select id="camera" value={camera.name} onChange={(e) => setView({ ...view, camera: e.target.value })}>
          {cameras.map((c) => <option key={c.name} value={c.name}>{c.name}{videoCameras.includes(c.name) ? "" : " (no video)"}</option>)}
        </select>
      </div>
      <div className="view-buttons" role="group" aria-label="Views">
        <button type="button" className="secondary" onClick={() => setMain(main === "viewer" ? "video" : "viewer")}>
          Make the {VIEW_NAMES[main === "viewer" ? "video" : "viewer"]} the large view
        </button>
        <button type="button" className="secondary" aria-pressed={enlarged} onClick={() => setEnlarged(!enlarged)}>
          {enlarged ? `Shrink the ${VIEW_NAMES[main]}` : `Enlarge the ${VIEW_NAMES[main]}`}
        </button>
      </div>
      <div className={`review-grid${enlarged ? " review-grid-enlarged" : ""}`} data-main={main}>
        <div className="viewer-box" style={{ order: main === "viewer" ? 0 : 1 }}>
          <Viewer3D trialId={trialId} />
        </div>
        <div className="video-box" style={{ order: main === "video" ? 0 : 1 }}>
          <VideoOverlay trialId={trialId} camera={camera} hasVideo={videoCameras.includes(camera.name)} markers={markers}
                        frames={frames} selected={view.markers} />
        </div>
      </div>
      <fieldset className="marker-picker">
        <legend>Markers: {view.markers.length} of {markers.names.length} selected (highlighted in the 3D view, the video and the charts)
          {view.markers.length > 0 && <> · <button type="button" className="link" onClick={() => setView({ ...viewRef.current, markers: [] })}>Clear the selection</button></>}
        </legend>
        {groups.map((group) => (
          <div key={group.title} className="marker-group" role="group" aria-label={group.title}>
            {groups.length > 1 && <div className="marker-group-title">{group.title} ({group.names.length})</div>}
            {group.names.map((label) => (
              <label key={label} className={view.markers.includes(label) ? "chip chip-on" : "chip"}>
                <input type="checkbox" checked={view.markers.includes(label)} onChange={() => select(label)} /> {label}
              </label>
            ))}
          </div>
        ))}
      </fieldset>
      {charts.notice && <div className="notice" role="status" data-testid="charts-left-out">{charts.notice}</div>}
      <div className="plots">
        {charts.charted.length === 0 && <p className="muted">Select markers to chart their x, y, z over time.</p>}
        {charts.charted.map((label) => <MarkerPlot key={label} markers={markers} label={label} frames={frames} onSeek={seek} />)}
        {quality && (
          <>
            <TimePlot title={`Rays per point (${scope}, mean)`} unit="rays" time_s={markers.time_s} frameRate={markers.frameRate}
                      frames={frames} onSeek={seek} lines={quality.rayLines} />
            <TimePlot title={`Largest distance between a point and its rays (${scope})`} unit="mm" time_s={markers.time_s} frameRate={markers.frameRate}
                      frames={frames} onSeek={seek} lines={quality.distanceLines} />
          </>
        )}
      </div>
      <h2>Error report</h2>
      <ProblemAlert error={reportError} action="Loading the report" />
      {report && <ErrorReport trialId={trialId} report={report} selected={view.markers} onSelect={select} />}
      <h2>Export</h2>
      <p><Link to={`/trials/${trialId}/kinematics`}>Joint kinematics (OpenSim scaling and IK, gait cycles), when the trial was processed with them</Link></p>
      <div className="exports">
        <a className="button" href={`${API_BASE}/trials/${trialId}/markers?format=c3d`} download>Markers C3D</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/markers?format=trc`} download>Markers TRC</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/markers?format=csv`} download>Markers CSV</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/joint-centres?format=trc`} download>Joint centres TRC</a>
        <a className="button" href={`${API_BASE}/trials/${trialId}/report`} download={`trial-${trialId}-report.json`}>Report JSON</a>
      </div>
    </section>
  );
}

function withoutFrame({ camera, markers, speed }: ReviewState): ViewState {
  return { camera, markers, speed };
}

/** The frame slider and read-out: re-rendered on a frame step, unlike the rest of the page. */
function FrameSlider({ frames, frameCount, time_s, frameRate, onSeek }: {
  frames: FrameStore; frameCount: number; time_s: Float64Array; frameRate: number; onSeek: (frame: number) => void;
}) {
  const frame = useFrame(frames);
  const time = time_s[frame] ?? frame / frameRate;
  return (
    <>
      <label htmlFor="frame">Frame</label>
      <input id="frame" type="range" min={0} max={frameCount - 1} value={frame} aria-valuetext={`frame ${frame}`}
             onChange={(e) => onSeek(Number(e.target.value))} />
      <output data-testid="frame-readout">{frame} / {frameCount - 1} · {time.toFixed(3)} s</output>
    </>
  );
}

/** x, y, z of one marker over time, the series built once per marker (not per frame step). */
function MarkerPlot({ markers, label, frames, onSeek }: { markers: MarkerColumns; label: string; frames: FrameStore; onSeek: (frame: number) => void }) {
  const { lines, gaps } = useMemo(() => {
    const series = markerSeries(markers, label);
    return { gaps: series.gaps, lines: [{ name: "x", values: series.x, color: AXIS_COLORS.x }, { name: "y", values: series.y, color: AXIS_COLORS.y },
                                        { name: "z", values: series.z, color: AXIS_COLORS.z }] };
  }, [markers, label]);
  return <TimePlot title={`${label} position`} unit="mm" time_s={markers.time_s} frameRate={markers.frameRate} frames={frames}
                   gaps={gaps} highlighted onSeek={onSeek} lines={lines} />;
}

function Viewer3D({ trialId }: { trialId: number }) {
  const viewer = useQuery({
    queryKey: queryKeys.viewer(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/viewer", { params: { path: { trial_id: trialId } } })),
    retry: false,
  });
  if (viewer.error) return <div className="viewer"><ProblemAlert error={viewer.error} action="Opening the 3D view" /></div>;
  if (!viewer.data) return <div className="viewer loading">Opening the 3D view…</div>;
  return <iframe className="viewer" title="3D view of the virtual markers, joint centres and cameras" src={viewer.data.url} />;
}

/**
 * The 3D view follows a frame once it has been still this long (ms), and at least this often while it keeps
 * changing (playback): each update makes the view redraw, which in software WebGL costs far more than a step.
 */
const VIEWER_SETTLE_MS = 150;
const VIEWER_MAX_WAIT_MS = 500;

/** Keep this browser's 3D views of the trial on the page's frame and selection (latest wins). */
function useViewerSync(trialId: number, frames: FrameStore, selected: string[]) {
  const pending = useRef<{ frame: number; selected: string[] } | null>(null);
  const busy = useRef(false);
  const tries = useRef(0);
  const key = selected.join(",");
  useEffect(() => {
    let timer: number | undefined;
    let waitingSince: number | null = null;
    const flush = async () => {
      waitingSince = null;
      if (busy.current || !pending.current) return;
      const body = pending.current;
      pending.current = null;
      busy.current = true;
      try {
        const answer = await api.PUT("/api/v1/trials/{trial_id}/viewer/state", { params: { path: { trial_id: trialId } }, body: { ...body, show_ground_truth: true } });
        // No 3D view connected yet (the frame is still loading): send the state again shortly, so that a
        // shared link's frame and selection reach the view when it opens.
        if (answer.data?.clients === 0 && !pending.current && tries.current < 40) {
          tries.current += 1;
          window.setTimeout(() => {
            if (!pending.current) pending.current = body;
            void flush();
          }, 500);
        }
      } finally {
        busy.current = false;
        if (pending.current) void flush();
      }
    };
    const later = () => {
      pending.current = { frame: frames.get(), selected: key ? key.split(",") : [] };
      const now = performance.now();
      waitingSince ??= now;
      window.clearTimeout(timer);
      timer = window.setTimeout(() => void flush(), Math.min(VIEWER_SETTLE_MS, Math.max(0, waitingSince + VIEWER_MAX_WAIT_MS - now)));
    };
    pending.current = { frame: frames.get(), selected: key ? key.split(",") : [] };
    void flush();
    const unsubscribe = frames.subscribe(later);
    return () => {
      unsubscribe();
      window.clearTimeout(timer);
    };
  }, [trialId, frames, key]);
}

/** Markers selected by clicking in the 3D view: adopted by the page when the viewer reports a newer pick. */
function useViewerPicks(trialId: number, onPick: (selected: string[]) => void) {
  const seen = useRef(0);
  const picks = useQuery({
    queryKey: queryKeys.viewerPicks(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/viewer/state", { params: { path: { trial_id: trialId } } })),
    refetchInterval: (query) => (query.state.error ? false : 1500),
    retry: false,
  });
  useEffect(() => {
    const data = picks.data;
    if (data && data.picks > seen.current) {
      seen.current = data.picks;
      onPick(data.selected);
    }
  }, [picks.data, onPick]);
}
