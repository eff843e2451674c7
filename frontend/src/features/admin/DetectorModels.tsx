/** The detector models of the lab (issue 8's registry): register a checkpoint, enable or disable one. */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { api, request, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import { Field } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";

export function DetectorModels() {
  const queryClient = useQueryClient();
  const models = useQuery({
    queryKey: queryKeys.detectorModels(),
    queryFn: async () => unwrap(await api.GET("/api/v1/detector-models", { params: { query: { limit: 200 } } })),
  });
  const refresh = () => void queryClient.invalidateQueries({ queryKey: queryKeys.detectorModels() });
  const toggle = useMutation({
    mutationFn: async ({ id, enabled }: { id: number; enabled: boolean }) => unwrap(enabled
      ? await api.POST("/api/v1/detector-models/{model_id}/disable", { params: { path: { model_id: id } } })
      : await api.POST("/api/v1/detector-models/{model_id}/enable", { params: { path: { model_id: id } } })),
    onSuccess: refresh,
  });
  const [name, setName] = useState("");
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  const register = async (file: File | undefined) => {
    if (!file) return;
    setError(null);
    if (!name.trim()) {
      setError(new Error("give the model a name first"));
      return;
    }
    setBusy(true);
    try {
      const query = new URLSearchParams({ name: name.trim(), filename: file.name });
      await request(`/detector-models?${query}`, { method: "POST", headers: { "Content-Type": "application/octet-stream" }, body: file });
      setName("");
      refresh();
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  return (
    <div className="card">
      <h2>Detector models</h2>
      <ProblemAlert error={models.error} action="Loading the detector models" />
      <table>
        <thead><tr><th>Name</th><th>Kind</th><th>Keypoints</th><th>Checksum</th><th>Scope</th><th>Enabled</th><th></th></tr></thead>
        <tbody>
          {models.data?.items.map((m) => (
            <tr key={m.id}>
              <td>{m.name}</td><td>{m.kind}</td><td>{m.keypoint_names.length}</td><td><code>{m.checksum.slice(0, 12)}…</code></td>
              <td>{m.lab_id === null ? "bundled" : "this lab"}</td><td>{m.is_enabled ? "yes" : "no"}</td>
              <td><button type="button" onClick={() => toggle.mutate({ id: m.id, enabled: m.is_enabled })}>{m.is_enabled ? "Disable" : "Enable"}</button></td>
            </tr>
          ))}
          {models.data?.items.length === 0 && <tr><td colSpan={7}>No model registered: trials use the bundled MediaPipe detector or uploaded detections.</td></tr>}
        </tbody>
      </table>
      <ProblemAlert error={toggle.error} action="Changing the model" />
      <div className="grid">
        <Field label="New model's name" name="model-name" value={name} onChange={(e) => setName(e.target.value)} />
      </div>
      <div className="upload">
        <label htmlFor="checkpoint">Keypoint R-CNN checkpoint (.pt, from anatomocap train)</label>
        <input id="checkpoint" type="file" accept=".pt,.pth" disabled={busy} onChange={(e) => void register(e.target.files?.[0])} />
      </div>
      {busy && <p role="status">Checking and storing the checkpoint…</p>}
      <ProblemAlert error={error} action="Registering the model" />
    </div>
  );
}
