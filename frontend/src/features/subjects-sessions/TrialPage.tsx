/**
 * One trial: upload its inputs (2D detections, or one video per camera, resumable; ground truth for
 * validation trials), process it (the processing dialog; not before every camera has its input) and watch
 * the job, then open the review. A later job's failure is shown beside the results it left. The job list is
 * asked again every `JOBS_POLL_MS`, so that a job started elsewhere (another tab, the API) shows up without a
 * reload; leaving the page mid-upload asks first.
 */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useCallback, useEffect, useState } from "react";
import { Link } from "react-router-dom";
import { api, request, unwrap } from "../../api/client";
import { syncSummary, type Sync } from "../../api/syncWords";
import type { Trial } from "../../api/types";
import { fileProblem } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import { checkFile, formatBytes, putDetections, uploadVideo, type UploadKind } from "../../api/upload";
import { isManager, useAuth } from "../../app/auth";
import { useLeaveWarning } from "../../components/leaveWarning";
import { usePageTitle } from "../../components/pageTitle";
import { ProblemAlert } from "../../components/ProblemAlert";
import { TrialCrumbs } from "../../components/TrialCrumbs";
import { JobProgress } from "./JobProgress";
import { ProcessDialog } from "./ProcessDialog";
import { failureSentence, missingInputs, type FailureProblem, type ProcessBody } from "./processChoice";

/** How often the trial's jobs are asked for (ms). */
const JOBS_POLL_MS = 5_000;

export function TrialPage({ id: trialId }: { id: number }) {
  const trial = useQuery({
    queryKey: queryKeys.trial(trialId),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}", { params: { path: { trial_id: trialId } } })),
  });
  if (trial.error) return <ProblemAlert error={trial.error} action="Loading the trial" />;
  if (!trial.data) return <p className="loading">Loading…</p>;
  return <TrialView trial={trial.data} />;
}

function TrialView({ trial }: { trial: Trial }) {
  const queryClient = useQueryClient();
  const [dialogOpen, setDialogOpen] = useState(false);
  const inputs = useQuery({
    queryKey: queryKeys.trialInputs(trial.id),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/inputs", { params: { path: { trial_id: trial.id } } })),
  });
  const rig = useQuery({
    queryKey: queryKeys.rig(trial.rig_id),
    queryFn: async () => unwrap(await api.GET("/api/v1/rigs/{rig_id}", { params: { path: { rig_id: trial.rig_id } } })),
  });
  const subject = useQuery({
    queryKey: queryKeys.subject(trial.subject_id),
    queryFn: async () => unwrap(await api.GET("/api/v1/subjects/{subject_id}", { params: { path: { subject_id: trial.subject_id } } })),
  });
  const results = useQuery({
    queryKey: queryKeys.results(trial.id), enabled: trial.status === "processed",
    queryFn: async () => unwrap(await api.GET("/api/v1/trials/{trial_id}/results", { params: { path: { trial_id: trial.id } } })),
  });
  const { me } = useAuth();
  const jobs = useQuery({
    queryKey: queryKeys.trialJobs(trial.id),
    queryFn: async () => unwrap(await api.GET("/api/v1/jobs", { params: { query: { trial_id: trial.id, limit: 5 } } })),
    refetchInterval: (query) => (query.state.error ? false : JOBS_POLL_MS),
  });
  usePageTitle(`${trial.name || `Trial ${trial.id}`} · subject ${trial.subject_code}`);
  const refresh = () => {
    process.reset();
    void queryClient.invalidateQueries({ queryKey: queryKeys.trialInputs(trial.id) });
    void queryClient.invalidateQueries({ queryKey: queryKeys.trial(trial.id) });
  };
  const process = useMutation({
    mutationFn: async (body: ProcessBody) => unwrap(await api.POST("/api/v1/trials/{trial_id}/process", {
      params: { path: { trial_id: trial.id } }, body: body as never })),
    onSuccess: () => {
      setDialogOpen(false);
      void queryClient.invalidateQueries({ queryKey: queryKeys.trialJobs(trial.id) });
      void queryClient.invalidateQueries({ queryKey: queryKeys.trial(trial.id) });
    },
  });
  const onFinished = useCallback(() => {
    void queryClient.invalidateQueries({ queryKey: queryKeys.trial(trial.id) });
    void queryClient.invalidateQueries({ queryKey: queryKeys.results(trial.id) });
  }, [queryClient, trial.id]);
  const latest = jobs.data?.items[0];
  // A new job (perhaps started elsewhere) changes the trial's status: ask for the trial again.
  const latestId = latest?.id;
  useEffect(() => {
    if (latestId !== undefined) void queryClient.invalidateQueries({ queryKey: queryKeys.trial(trial.id) });
  }, [latestId, queryClient, trial.id]);
  const missing = inputs.data ? missingInputs(inputs.data.missing_cameras, rig.data?.cameras.length ?? inputs.data.missing_cameras.length) : null;
  const failure = trial.latest_failure;
  const processed = trial.status === "processed";
  return (
    <section>
      <TrialCrumbs trial={trial} trialLink={false} />
      <h1>{trial.name || `Trial ${trial.id}`} <span className={`status status-${trial.status}`} data-testid="trial-status">{trial.status}</span></h1>
      <p className="muted">Subject {trial.subject_code} · {trial.kind} trial · rig {rig.data?.name ?? trial.rig_id} · calibration {trial.calibration_id}</p>
      {(processed || failure) && (
        <div className="results">
          {processed && <Link className="button" to={`/trials/${trial.id}/review`}>Open the review</Link>}
          {failure && (
            <div className="problem" role="status" data-testid="trial-failure">
              {failureSentence(failure.stage, failure.problem as FailureProblem | null)}
              {processed && <span className="muted"> The earlier results stay available.</span>}
            </div>
          )}
        </div>
      )}
      <div className="columns">
        <div className="card">
          <h2>Inputs</h2>
          <ProblemAlert error={inputs.error} action="Loading the inputs" />
          <FileUpload kind="detections" label="2D detections (.npz)" accept=".npz"
                      present={inputs.data?.detections ? `${formatBytes(inputs.data.detections.size_bytes)} stored` : null}
                      send={(file, progress) => putDetections(trial.id, file, progress)} onDone={refresh} />
          <h3>Videos, one per camera</h3>
          {rig.data?.cameras.map((camera) => {
            const stored = inputs.data?.videos.find((v) => v.camera === camera.name);
            const open = inputs.data?.uploads.find((u) => u.camera === camera.name);
            return (
              <FileUpload key={camera.name} kind="video" label={camera.name} accept="video/*,.mp4,.mov,.avi,.mkv"
                          present={stored ? `${formatBytes(stored.size_bytes)} stored` : null}
                          interrupted={open && !stored ? `An upload of this camera's video stopped at ${formatBytes(open.offset)} of ${formatBytes(open.size_bytes)} (${Math.floor((open.offset / open.size_bytes) * 100)} %): choose the same file again to resume it from there.` : null}
                          send={(file, progress) => uploadVideo(trial.id, camera.name, file, (p) => progress(p.fraction, p.retrying, p.sentBytes))}
                          onDone={refresh} />
            );
          })}
          {trial.kind === "validation" && <GroundTruthUpload trialId={trial.id} present={!!inputs.data?.ground_truth} onDone={refresh} />}
        </div>
        <div className="card">
          <h2>Processing</h2>
          <button type="button" onClick={() => { process.reset(); setDialogOpen(true); }}
                  disabled={!inputs.data || missing !== null || trial.status === "processing"}
                  aria-describedby={missing ? "missing-inputs" : undefined}>
            {latest ? "Process again…" : "Process the trial…"}
          </button>
          {missing && <p id="missing-inputs" className="notice" data-testid="missing-inputs">{missing}</p>}
          {latest && <JobProgress key={latest.id} initial={latest} onFinished={onFinished} />}
          {!latest && jobs.isSuccess && <p className="muted">Not processed yet.</p>}
          {rig.data && !rig.data.hardware_synchronised && !results.data?.synchronisation && (
            <p className="muted">This rig’s cameras are not triggered together: the processing finds their time offsets from the person’s movement.</p>
          )}
        </div>
        {results.data?.synchronisation && <SyncPanel sync={results.data.synchronisation} />}
      </div>
      <ProcessDialog open={dialogOpen} again={latest !== undefined} subject={subject.data} fromVideo={!inputs.data?.detections}
                     cameras={rig.data?.cameras.map((c) => c.name) ?? []} lastSync={results.data?.synchronisation ?? null}
                     canOverrideSync={isManager(me)}
                     pending={process.isPending} error={process.error} onStart={(body) => process.mutate(body)}
                     onClose={() => setDialogOpen(false)} />
    </section>
  );
}

/** How the cameras were synchronised, in words: each camera's offset and confidence, the frames used. */
function SyncPanel({ sync }: { sync: Sync }) {
  const summary = syncSummary(sync);
  return (
    <div className="card" data-testid="sync-panel">
      <h2>Camera timing</h2>
      <p>{summary.heading}</p>
      <ul>{summary.cameras.map((line) => <li key={line}>{line}</li>)}</ul>
      {summary.note && <p className="muted">{summary.note}</p>}
      <p className="muted">{summary.span}</p>
      {summary.warnings.map((warning) => <p key={warning} className="notice">{warning}</p>)}
    </div>
  );
}

interface FileUploadProps {
  kind: UploadKind;
  label: string;
  accept: string;
  present: string | null;
  send: (file: File, progress: (fraction: number, note?: string | null, sentBytes?: number) => void) => Promise<void>;
  onDone: () => void;
  /** An earlier upload left unfinished (after a reload or a closed tab), and how to resume it. */
  interrupted?: string | null;
}

function FileUpload({ kind, label, accept, present, send, onDone, interrupted }: FileUploadProps) {
  const [fraction, setFraction] = useState<number | null>(null);
  const [bytes, setBytes] = useState<{ sent: number; total: number } | null>(null);
  const [note, setNote] = useState<string | null>(null);
  const [error, setError] = useState<unknown>(null);
  const [invalid, setInvalid] = useState<string | null>(null);
  const [uploading, setUploading] = useState(false);
  useLeaveWarning(uploading);
  const choose = async (file: File | undefined) => {
    if (!file) return;
    setError(null);
    const invalidReason = checkFile(kind, file);
    setInvalid(invalidReason);
    if (invalidReason) return;
    setFraction(0);
    setBytes({ sent: 0, total: file.size });
    setUploading(true);
    try {
      await send(file, (f, n, sent) => {
        setFraction(f);
        setNote(n ?? null);
        setBytes({ sent: sent ?? f * file.size, total: file.size });
      });
      setNote(null);
      onDone();
    } catch (e) {
      setError(e);
      setFraction(null);
    } finally {
      setUploading(false);
    }
  };
  const id = `upload-${kind}-${label}`.replace(/[^A-Za-z0-9_-]/g, "-");
  return (
    <div className="upload" data-testid={id}>
      <label htmlFor={id}>{label}</label>
      <input id={id} type="file" accept={accept} onChange={(e) => void choose(e.target.files?.[0])} />
      {present && <span className="muted"> {present}</span>}
      {fraction !== null && <progress max={1} value={fraction} aria-label={`${label} upload`}>{Math.round(fraction * 100)} %</progress>}
      {fraction !== null && <span className="muted" data-testid="upload-bytes"> {Math.floor(fraction * 100)} %{bytes ? ` · ${formatBytes(bytes.sent)} of ${formatBytes(bytes.total)}` : ""}</span>}
      {interrupted && fraction === null && <div className="notice" role="status">{interrupted}</div>}
      {note && <div className="muted" role="status">{note}</div>}
      {invalid && <div className="field-error" role="alert">{invalid}</div>}
      <ProblemAlert error={error} action={`Uploading ${label}`} />
    </div>
  );
}

function GroundTruthUpload({ trialId, present, onDone }: { trialId: number; present: boolean; onDone: () => void }) {
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  const choose = async (file: File | undefined) => {
    if (!file) return;
    const format = file.name.split(".").pop()?.toLowerCase();
    setError(null);
    if (!format || !["c3d", "trc", "tsv"].includes(format)) {
      setError(fileProblem(`${file.name} is not a marker recording (.c3d, .trc or Qualisys .tsv)`));
      return;
    }
    setBusy(true);
    try {
      await request(`/trials/${trialId}/ground-truth?format=${format}&marker_set=auto`, {
        method: "PUT", headers: { "Content-Type": "application/octet-stream" }, body: file });
      onDone();
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  return (
    <div className="upload">
      <label htmlFor="ground-truth">Ground truth (marker-based recording: .c3d, .trc, .tsv)</label>
      <input id="ground-truth" type="file" accept=".c3d,.trc,.tsv" disabled={busy} onChange={(e) => void choose(e.target.files?.[0])} />
      {present && <span className="muted"> stored</span>}
      <ProblemAlert error={error} action="Uploading the ground truth" />
    </div>
  );
}
