/**
 * Lab managers and admins: rename a rig, say whether its cameras are triggered together (else a trial's
 * processing finds their time offsets from the person's movement), retire it (kept for the trials recorded on
 * it, offered for no new one) or bring it back, and delete one that nothing refers to. Retiring and deleting
 * ask to be confirmed.
 */
import { useMutation, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent } from "react";
import { api, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import type { Rig } from "../../api/types";
import { ProblemAlert } from "../../components/ProblemAlert";

type Confirming = "retire" | "delete" | null;

export function RigActions({ rig }: { rig: Rig }) {
  const queryClient = useQueryClient();
  const path = { params: { path: { rig_id: rig.id } } };
  const [renaming, setRenaming] = useState(false);
  const [name, setName] = useState(rig.name);
  const [confirming, setConfirming] = useState<Confirming>(null);
  const done = () => {
    setRenaming(false);
    setConfirming(null);
    void queryClient.invalidateQueries({ queryKey: queryKeys.rigs() });
    void queryClient.invalidateQueries({ queryKey: queryKeys.rig(rig.id) });
  };
  const rename = useMutation({
    mutationFn: async () => unwrap(await api.PATCH("/api/v1/rigs/{rig_id}", { ...path, body: { name } })), onSuccess: done });
  const synchronised = useMutation({
    mutationFn: async (hardware_synchronised: boolean) => unwrap(await api.PATCH("/api/v1/rigs/{rig_id}", { ...path, body: { hardware_synchronised } })),
    onSuccess: done });
  const retire = useMutation({ mutationFn: async () => unwrap(await api.POST("/api/v1/rigs/{rig_id}/retire", path)), onSuccess: done });
  const restore = useMutation({ mutationFn: async () => unwrap(await api.POST("/api/v1/rigs/{rig_id}/restore", path)), onSuccess: done });
  const remove = useMutation({ mutationFn: async () => { unwrap(await api.DELETE("/api/v1/rigs/{rig_id}", path)); }, onSuccess: done });
  const error = rename.error ?? synchronised.error ?? retire.error ?? restore.error ?? remove.error;
  return (
    <div className="rig-actions">
      {renaming ? (
        <form className="inline" aria-label={`Rename rig ${rig.name}`} onSubmit={(e: FormEvent) => { e.preventDefault(); rename.mutate(); }}>
          <label htmlFor={`rig-name-${rig.id}`}>New name</label>
          <input id={`rig-name-${rig.id}`} value={name} maxLength={120} onChange={(e) => setName(e.target.value)} />
          <button type="submit" disabled={rename.isPending || name.trim() === ""}>Save name</button>
          <button type="button" className="secondary" onClick={() => { setRenaming(false); setName(rig.name); }}>Cancel</button>
        </form>
      ) : confirming ? (
        <div className="confirm" role="group" aria-label="Confirm">
          <span>
            {confirming === "retire"
              ? `Retire ${rig.name}? It is hidden from new trials; the trials recorded on it keep it.`
              : `Delete ${rig.name}? This cannot be undone.`}
          </span>
          <button type="button" className="danger" disabled={retire.isPending || remove.isPending}
                  onClick={() => (confirming === "retire" ? retire.mutate() : remove.mutate())}>
            {confirming === "retire" ? "Yes, retire" : "Yes, delete"}
          </button>
          <button type="button" className="secondary" onClick={() => setConfirming(null)}>Cancel</button>
        </div>
      ) : (
        <span className="actions">
          <button type="button" className="secondary" onClick={() => setRenaming(true)}>Rename</button>
          <label className="check">
            <input type="checkbox" checked={rig.hardware_synchronised} disabled={synchronised.isPending}
                   onChange={(e) => synchronised.mutate(e.target.checked)} />
            <span>Cameras triggered together</span>
          </label>
          {rig.retired_at
            ? <button type="button" className="secondary" onClick={() => restore.mutate()} disabled={restore.isPending}>Bring back into use</button>
            : <button type="button" className="secondary" onClick={() => setConfirming("retire")}>Retire rig</button>}
          <button type="button" className="secondary" onClick={() => setConfirming("delete")}>Delete rig</button>
        </span>
      )}
      <ProblemAlert error={error} action="Changing the rig" />
    </div>
  );
}
