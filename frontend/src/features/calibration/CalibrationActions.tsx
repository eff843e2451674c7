/** Activate or retire a calibration (lab managers and admins; retiring asks first); the API's answer shown beside
 * the buttons. */
import { useMutation, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { api, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import type { Calibration } from "../../api/types";
import { isManager, useAuth } from "../../app/auth";
import { ProblemAlert } from "../../components/ProblemAlert";

export function CalibrationActions({ calibration }: { calibration: Calibration }) {
  const queryClient = useQueryClient();
  const path = { params: { path: { calibration_id: calibration.id } } };
  const { me } = useAuth();
  const done = () => {
    void queryClient.invalidateQueries({ queryKey: queryKeys.calibrations(calibration.rig_id) });
    // Activating a calibration sets the rig's cameras: the rig cards show them at once.
    void queryClient.invalidateQueries({ queryKey: queryKeys.rigs() });
    void queryClient.invalidateQueries({ queryKey: queryKeys.rig(calibration.rig_id) });
    void queryClient.invalidateQueries({ queryKey: queryKeys.calibration(calibration.id) });
  };
  const activate = useMutation({ mutationFn: async () => unwrap(await api.POST("/api/v1/calibrations/{calibration_id}/activate", path)), onSuccess: done });
  const [confirming, setConfirming] = useState(false);
  const retire = useMutation({ mutationFn: async () => unwrap(await api.POST("/api/v1/calibrations/{calibration_id}/retire", path)),
                               onSuccess: () => { setConfirming(false); done(); } });
  if (!isManager(me)) return null;
  return (
    <span className="actions">
      {calibration.status !== "active" && calibration.status !== "retired" && (
        <button type="button" onClick={() => activate.mutate()} disabled={activate.isPending}>Activate #{calibration.id}</button>
      )}
      {calibration.status === "active" && !confirming && (
        <button type="button" className="secondary" onClick={() => setConfirming(true)}>Retire #{calibration.id}…</button>
      )}
      {calibration.status === "active" && confirming && (
        <span className="confirm" role="group" aria-label={`Retire calibration #${calibration.id}`}>
          New trials on this rig will need another calibration; trials made with this one keep it.{" "}
          <button type="button" className="danger" onClick={() => retire.mutate()} disabled={retire.isPending}>Yes, retire #{calibration.id}</button>{" "}
          <button type="button" className="secondary" onClick={() => setConfirming(false)}>Cancel</button>
        </span>
      )}
      <ProblemAlert error={activate.error ?? retire.error} action="Changing the calibration" />
    </span>
  );
}
