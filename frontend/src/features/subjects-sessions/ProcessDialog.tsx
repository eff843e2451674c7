/**
 * The processing dialog of a trial: what will run (the parts, the detector, the augmenter, the
 * triangulation method) with defaults for the subject, a sentence where something cannot run and what to do,
 * then the process request. The same dialog processes again.
 */
import { useQuery } from "@tanstack/react-query";
import { useEffect, useRef, useState } from "react";
import { Link } from "react-router-dom";
import { api, request, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import type { Subject } from "../../api/types";
import { Select } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";
import {
  PART_NOTES, PARTS, cannotRun, choiceNotes, defaultChoice, methodDefault, methodOptions, processBody, stageLabel,
  type Method, type ProcessBody, type ProcessChoice,
} from "./processChoice";
import { initialOffsetsMs, syncRequest, type Sync, type SyncChoice } from "../../api/syncWords";

interface Props {
  open: boolean;
  again: boolean;
  subject: Subject | undefined;
  /** Whether detection runs on the videos (no 2D detections uploaded): the detector is then a choice. */
  fromVideo: boolean;
  /** The rig's cameras, the last job's synchronisation (the offsets to start from), and whether the user may
   * give offsets by hand (lab managers). */
  cameras: string[];
  lastSync: Sync | null;
  canOverrideSync: boolean;
  pending: boolean;
  error: unknown;
  onStart: (body: ProcessBody) => void;
  onClose: () => void;
}

export function ProcessDialog({ open, again, subject, fromVideo, cameras, lastSync, canOverrideSync, pending, error, onStart,
                               onClose }: Props) {
  const dialog = useRef<HTMLDialogElement>(null);
  const [choice, setChoice] = useState<ProcessChoice>(() => defaultChoice(subject));
  const [sync, setSync] = useState<SyncChoice>("default");
  const [offsetsMs, setOffsetsMs] = useState<Record<string, string>>({});
  const [syncError, setSyncError] = useState<string | null>(null);
  useEffect(() => {
    const element = dialog.current;
    if (!element) return;
    if (open && !element.open) {
      setChoice(defaultChoice(subject));
      setSync("default");
      setOffsetsMs(initialOffsetsMs(cameras, lastSync));
      setSyncError(null);
      element.showModal();
    } else if (!open && element.open) element.close();
  }, [open, subject, cameras, lastSync]);
  const start = () => {
    const synced = syncRequest(sync, cameras, offsetsMs);
    if ("error" in synced) {
      setSyncError(synced.error);
      return;
    }
    setSyncError(null);
    onStart({ ...processBody(choice), ...(synced.sync === undefined ? {} : { sync: synced.sync }) });
  };
  const detectors = useQuery({
    queryKey: queryKeys.detectorModels(), enabled: open && fromVideo,
    queryFn: async () => unwrap(await api.GET("/api/v1/detector-models", { params: { query: { enabled: true, limit: 100 } } })),
  });
  const augmenters = useQuery({
    queryKey: queryKeys.augmenterModels(), enabled: open,
    queryFn: async () => unwrap(await api.GET("/api/v1/augmenter-models", { params: { query: { enabled: true, limit: 100 } } })),
  });
  const openapi = useQuery({
    queryKey: queryKeys.openapi(), enabled: open, staleTime: Infinity,
    queryFn: async () => (await request("/openapi.json")).json() as Promise<unknown>,
  });
  const serviceDefault = methodDefault(openapi.data);
  const title = again ? "Process the trial again" : "Process the trial";
  const setPart = (part: (typeof PARTS)[number], on: boolean) => setChoice({ ...choice, parts: { ...choice.parts, [part]: on } });
  return (
    <dialog ref={dialog} className="process-dialog" aria-labelledby="process-dialog-title" onClose={onClose}>
      <form method="dialog" onSubmit={(e) => { e.preventDefault(); start(); }}>
        <h2 id="process-dialog-title">{title}</h2>
        <fieldset>
          <legend>What will run</legend>
          <label className="check"><input type="checkbox" checked disabled /> <span>{stageLabel("detect")} and {stageLabel("triangulate")} <span className="muted">(always)</span></span></label>
          {PARTS.map((part) => {
            const blocked = cannotRun(part, subject);
            return (
              <div key={part}>
                <label className="check">
                  <input type="checkbox" checked={choice.parts[part] && !blocked} disabled={blocked !== null}
                         onChange={(e) => setPart(part, e.target.checked)} />
                  <span>{stageLabel(part)} <span className="muted">— {PART_NOTES[part]}</span></span>
                </label>
                {blocked && (
                  <p className="notice" data-testid={`cannot-run-${part}`}>
                    {blocked} {subject && <Link to={`/subjects/${subject.id}`}>Open subject {subject.code}</Link>}
                  </p>
                )}
              </div>
            );
          })}
        </fieldset>
        <div className="grid">
          {fromVideo && (
            <Select label="Detector (2D keypoints from the videos)" value={choice.detector}
                    onChange={(detector) => setChoice({ ...choice, detector })}
                    options={[{ value: "mediapipe", label: "MediaPipe (built in)" },
                              ...(detectors.data?.items ?? []).filter((m) => m.kind === "keypoint-rcnn").map((m) => ({ value: `model:${m.id}`, label: m.name }))]} />
          )}
          <Select label="Augmenter (anatomical markers)" value={choice.augmenter}
                  onChange={(augmenter) => setChoice({ ...choice, augmenter })}
                  options={[{ value: "default", label: "The lab's default" }, { value: "opencap", label: "OpenCap" },
                            ...(augmenters.data?.items ?? []).map((m) => ({ value: `model:${m.id}`, label: m.name }))]} />
          <Select label="Triangulation" value={choice.method ?? serviceDefault ?? ""}
                  onChange={(method) => setChoice({ ...choice, method: (method || null) as Method | null })}
                  options={methodOptions(serviceDefault)} />
        </div>
        <details data-testid="process-advanced">
          <summary>Advanced: camera timing</summary>
          <Select label="Cameras started together?" value={sync} onChange={(value) => setSync(value as SyncChoice)}
                  options={[{ value: "default", label: "As the rig says" },
                            { value: "auto", label: "No: find the time offsets from the person’s movement" },
                            { value: "none", label: "Yes: the cameras are triggered together" },
                            ...(canOverrideSync ? [{ value: "given", label: "No: use the offsets below" }] : [])]} />
          {sync === "given" && (
            <fieldset>
              <legend>Time offsets (ms): when each camera started after the reference camera (0)</legend>
              {cameras.map((camera) => (
                <label key={camera}>{camera}{" "}
                  <input type="text" inputMode="decimal" value={offsetsMs[camera] ?? ""} aria-label={`Offset of ${camera} (ms)`}
                         onChange={(e) => setOffsetsMs({ ...offsetsMs, [camera]: e.target.value })} />
                </label>
              ))}
            </fieldset>
          )}
          {syncError && <div className="field-error" role="alert">{syncError}</div>}
        </details>
        {choiceNotes(choice, subject).map((note) => <p key={note} className="muted">{note}</p>)}
        <ProblemAlert error={error} action="Starting the processing" />
        <div className="dialog-buttons">
          <button type="submit" disabled={pending}>{pending ? "Starting…" : "Start processing"}</button>
          <button type="button" className="secondary" onClick={onClose}>Cancel</button>
        </div>
      </form>
    </dialog>
  );
}
