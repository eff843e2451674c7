/**
 * Lab managers: the rigs (rename, retire, delete), their calibrations (import a Pose2Sim/anipose .toml or a
 * Qualisys .qca.txt as a draft, its cameras matched to the rig's and the matching shown; run a wand
 * calibration), activate/retire.
 */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent } from "react";
import { Link } from "react-router-dom";
import { api, request, unwrap } from "../../api/client";
import { asProblem, fieldErrors, fileProblem } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import { checkFile } from "../../api/upload";
import type { Rig } from "../../api/types";
import { Field } from "../../components/Field";
import { calibrationMethodLabel } from "../../components/figures";
import { ProblemAlert } from "../../components/ProblemAlert";
import { cameraMapping } from "./cameraMapping";
import { CalibrationActions } from "./CalibrationActions";
import { CaptureAgents } from "./CaptureAgents";
import { RigActions } from "./RigActions";

export function RigsPage() {
  const rigs = useQuery({ queryKey: queryKeys.rigs(), queryFn: async () => unwrap(await api.GET("/api/v1/rigs", { params: { query: { limit: 200, include_retired: true } } })) });
  return (
    <section>
      <h1>Rigs &amp; calibrations</h1>
      <ProblemAlert error={rigs.error} action="Loading the rigs" />
      {rigs.data?.items.map((rig) => <RigCard key={rig.id} rig={rig} />)}
      {rigs.data?.items.length === 0 && <p>No rig yet.</p>}
      <NewRig />
    </section>
  );
}

function RigCard({ rig }: { rig: Rig }) {
  const queryClient = useQueryClient();
  const calibrations = useQuery({
    queryKey: queryKeys.calibrations(rig.id),
    queryFn: async () => unwrap(await api.GET("/api/v1/calibrations", { params: { query: { rig_id: rig.id, limit: 100 } } })),
  });
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState<string | null>(null);
  const refresh = () => {
    void queryClient.invalidateQueries({ queryKey: queryKeys.calibrations(rig.id) });
    void queryClient.invalidateQueries({ queryKey: queryKeys.rigs() });
  };
  const refused = (kind: "calibration" | "wand", file: File) => {
    const reason = checkFile(kind, file);
    // The wrong kind of file is named as such even when it is also too large.
    const wrongKind = checkFile(kind, { name: file.name, type: file.type, size: 1 }) !== null;
    if (reason) setError(fileProblem(reason, wrongKind ? "invalid-file" : "content-too-large"));
    return reason !== null;
  };
  const uploadCalibration = async (file: File | undefined) => {
    if (!file) return;
    setError(null);
    if (refused("calibration", file)) return;
    const body = new FormData();
    body.set("rig_id", String(rig.id));
    body.set("file", file, file.name);
    setBusy("Uploading the calibration…");
    try {
      await request("/calibrations", { method: "POST", body });
      refresh();
    } catch (e) {
      setError(e);
    } finally {
      setBusy(null);
    }
  };
  const uploadWand = async (file: File | undefined) => {
    if (!file) return;
    setError(null);
    if (refused("wand", file)) return;
    setBusy("Sending the wand recording…");
    try {
      const job = await (await request(`/rigs/${rig.id}/calibrations/mocap`, {
        method: "POST", headers: { "Content-Type": "application/octet-stream" }, body: file })).json();
      setBusy(`Calibration job ${job.id} queued; the draft appears below when it has finished.`);
    } catch (e) {
      setError(e);
      setBusy(null);
    }
  };
  const retired = rig.retired_at !== null && rig.retired_at !== undefined;
  return (
    <article className={retired ? "card retired" : "card"} aria-label={`Rig ${rig.name}`}>
      <div className="rig-head">
        <h2>{rig.name} {retired && <span className="status status-retired-rig">retired</span>}</h2>
        <RigActions rig={rig} />
      </div>
      {retired && <p className="muted">Retired {new Date(rig.retired_at as string).toLocaleDateString()}: not offered for new trials; the trials recorded on it keep it.</p>}
      <p className="muted">{rig.cameras.length > 0 ? `Cameras: ${rig.cameras.map((c) => c.name).join(", ")}` : "This rig has no cameras yet: the first calibration names them."}</p>
      {(calibrations.data?.items.length ?? 0) > 0 && <table>
        <thead><tr><th>Calibration</th><th>Method</th><th>Status</th><th>Source</th><th>Cameras matched</th><th>Created</th><th>Actions</th></tr></thead>
        <tbody>
          {calibrations.data?.items.map((c) => (
            <tr key={c.id}>
              <td><Link to={`/calibrations/${c.id}`}>#{c.id}</Link></td><td>{calibrationMethodLabel(c.method)}</td>
              <td><span className={`status status-${c.status}`} data-testid={`calibration-${c.id}-status`}>{c.status}</span></td>
              <td>{c.source_name}</td>
              <td className="camera-mapping" data-testid={`calibration-${c.id}-mapping`}>
                {cameraMapping(c.cameras).split(", ").map((pair, i, all) => <span key={pair} className="pair">{pair}{i < all.length - 1 ? ", " : ""}</span>)}
              </td>
              <td>{new Date(c.created_at).toLocaleString()}</td>
              <td><CalibrationActions calibration={c} /></td>
            </tr>
          ))}
        </tbody>
      </table>}
      {calibrations.isPending && <p className="loading">Loading the calibrations…</p>}
      {calibrations.data?.items.length === 0 && <p className="muted">{retired ? "No calibration." : "No calibration yet: upload a file or calibrate from a wand recording below."}</p>}
      {!retired && <div className="upload">
        <label htmlFor={`calibration-${rig.id}`}>Upload a calibration (Pose2Sim/anipose .toml or Qualisys .qca.txt)</label>
        <input id={`calibration-${rig.id}`} type="file" accept=".toml,.qca.txt,.qca,.txt" onChange={(e) => void uploadCalibration(e.target.files?.[0])} />
      </div>}
      {!retired && <p className="muted">A file’s camera names are matched to the rig’s without case and punctuation: <code>cam_01</code> in the file is camera <code>cam01</code>.</p>}
      {!retired && <div className="upload">
        <label htmlFor={`wand-${rig.id}`}>Calibrate from a wand recording (.npz)</label>
        <input id={`wand-${rig.id}`} type="file" accept=".npz" onChange={(e) => void uploadWand(e.target.files?.[0])} />
      </div>}
      {busy && <p role="status">{busy}</p>}
      <ProblemAlert error={error ?? calibrations.error} action="Calibration" />
      <CaptureAgents rigId={rig.id} />
    </article>
  );
}

function NewRig() {
  const queryClient = useQueryClient();
  const [name, setName] = useState("");
  const [cameras, setCameras] = useState("");
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/rigs", { body: {
      name, description: "", cameras: cameras.split(/[\s,]+/).filter(Boolean) } as never })),
    onSuccess: () => {
      setName("");
      setCameras("");
      void queryClient.invalidateQueries({ queryKey: queryKeys.rigs() });
    },
  });
  const errors = create.error ? fieldErrors(asProblem(create.error)) : {};
  return (
    <form className="card" aria-label="New rig" noValidate onSubmit={(e: FormEvent) => { e.preventDefault(); create.mutate(); }}>
      <h2>New rig</h2>
      <div className="grid">
        <Field label="Name" name="name" value={name} onChange={(e) => setName(e.target.value)} error={errors.name} />
        <Field label="Cameras (comma-separated, or empty: from the first calibration)" name="cameras" value={cameras}
               onChange={(e) => setCameras(e.target.value)} error={errors.cameras ?? errors["0"]} />
      </div>
      {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the rig" />}
      <button type="submit" disabled={create.isPending}>Create rig</button>
    </form>
  );
}
