/**
 * A job followed live (server-sent events from /jobs/{id}/events): overall bar, each stage, per-camera bars
 * while it detects from video, the problem. Stages by their names for people (`stageLabel`).
 */
import { useQueryClient } from "@tanstack/react-query";
import { useEffect, useState } from "react";
import { API_BASE } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import type { Job } from "../../api/types";
import { ProblemAlert } from "../../components/ProblemAlert";
import { stageLabel } from "./processChoice";
import { cameraRows, detectionSecondsLeft, formatTimeLeft, runningDetection, secondsLeft, type DetectionProgress } from "./progressRows";

export function stageRows(job: Job): { stage: string; state: "done" | "running" | "waiting" | "failed"; seconds?: number }[] {
  const running = job.stage;
  const current = running ? job.stages.indexOf(running) : job.status === "succeeded" ? job.stages.length : -1;
  return job.stages.map((stage, i) => {
    const seconds = job.timings[stage];
    if (seconds !== undefined || i < current) return { stage, state: "done", seconds };
    if (stage === running) return { stage, state: job.status === "failed" ? "failed" : job.status === "running" ? "running" : "waiting" };
    return { stage, state: "waiting" };
  });
}

export function JobProgress({ initial, onFinished }: { initial: Job; onFinished?: (job: Job) => void }) {
  const [job, setJob] = useState(initial);
  const [connection, setConnection] = useState<"live" | "reconnecting">("live");
  const queryClient = useQueryClient();
  useEffect(() => {
    setJob(initial);
    if (["succeeded", "failed", "cancelled"].includes(initial.status)) return;
    const source = new EventSource(`${API_BASE}/jobs/${initial.id}/events`, { withCredentials: true });
    source.addEventListener("job", (event) => {
      setConnection("live");
      setJob(JSON.parse((event as MessageEvent).data) as Job);
    });
    source.addEventListener("end", () => {
      source.close();
      const trialId = initial.trial_id;
      if (trialId === null) return;
      void queryClient.invalidateQueries({ queryKey: queryKeys.trial(trialId) });
      void queryClient.invalidateQueries({ queryKey: queryKeys.trialJobs(trialId) });
    });
    source.onerror = () => setConnection("reconnecting");
    return () => source.close();
  }, [initial, queryClient]);
  useEffect(() => {
    if (["succeeded", "failed", "cancelled"].includes(job.status)) onFinished?.(job);
  }, [job, onFinished]);
  const detection = runningDetection(job);
  // While it detects from video, the worker's estimate below replaces the one from the overall progress.
  const left = detection ? null : secondsLeft(job, Date.now());
  return (
    <div className="job" aria-label={`Job ${job.id}`}>
      <div className="job-head">
        <strong>Job {job.id}</strong> <span className={`status status-${job.status}`} data-testid="job-status">{job.status}</span>
        {connection === "reconnecting" && <span className="muted"> (connection lost, reconnecting…)</span>}
      </div>
      <progress max={1} value={job.progress} aria-label="Overall progress">{Math.round(job.progress * 100)} %</progress>
      <span className="muted" data-testid="job-time-left"> {Math.floor(job.progress * 100)} %{left !== null ? ` · ${formatTimeLeft(left)}` : ""}</span>
      <ol className="stages">
        {stageRows(job).map((row) => (
          <li key={row.stage} className={`stage stage-${row.state}`}>
            <span>{stageLabel(row.stage)}</span> <span className="muted">{row.state}{row.seconds !== undefined ? ` · ${row.seconds.toFixed(1)} s` : ""}</span>
          </li>
        ))}
      </ol>
      {detection && <CameraProgress detection={detection} heartbeatAt={job.heartbeat_at} />}
      <ProblemAlert error={job.problem} action={stageLabel(job.stage)} />
    </div>
  );
}

/** Detection from video: a bar per camera (frames done of its frame count) and the worker's time left. */
function CameraProgress({ detection, heartbeatAt }: { detection: DetectionProgress; heartbeatAt: string | null }) {
  const left = detectionSecondsLeft(detection, heartbeatAt, Date.now());
  return (
    <div className="camera-progress" data-testid="camera-progress">
      <div>
        Detection{left !== null && <span className="muted" data-testid="detection-time-left"> · {formatTimeLeft(left)}</span>}
        {detection.frames_per_s !== null && <span className="muted"> · {detection.frames_per_s.toFixed(0)} frames/s</span>}
      </div>
      <ul>
        {cameraRows(detection).map((row) => (
          <li key={row.camera} data-testid={`camera-progress-${row.camera}`}>
            <span className="camera-name">{row.camera}</span>{" "}
            <progress max={1} value={row.fraction} aria-label={`Detection in ${row.camera}`}>{Math.round(row.fraction * 100)} %</progress>{" "}
            <span className="muted">{row.label}</span>
          </li>
        ))}
      </ul>
    </div>
  );
}
