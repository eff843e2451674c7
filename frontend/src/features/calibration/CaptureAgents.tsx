/** The capture agents of a rig (issue 7): their state, and start/stop recording into a trial. */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { api, unwrap } from "../../api/client";
import { queryKeys } from "../../api/queryKeys";
import { Field } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";

interface AgentState {
  status?: string;
  message?: string;
  cameras?: { name: string; ok: boolean; error?: string | null }[];
  trial_id?: number | null;
  frames_recorded?: number;
  spool_bytes?: number;
}

export function CaptureAgents({ rigId }: { rigId: number }) {
  const queryClient = useQueryClient();
  const agents = useQuery({
    queryKey: queryKeys.agents(rigId),
    queryFn: async () => unwrap(await api.GET("/api/v1/agents", { params: { query: { rig_id: rigId, limit: 50 } } })),
    refetchInterval: 5_000,
  });
  const [trial, setTrial] = useState("");
  const command = useMutation({
    mutationFn: async ({ agentId, action }: { agentId: number; action: "start" | "stop" }) =>
      unwrap(await api.POST("/api/v1/agents/{agent_id}/commands", {
        params: { path: { agent_id: agentId } },
        body: { action, trial_id: action === "start" ? Number(trial) : null, process: action === "start" } })),
    onSuccess: () => void queryClient.invalidateQueries({ queryKey: queryKeys.agents(rigId) }),
  });
  const items = agents.data?.items.filter((a) => a.rig_id === rigId) ?? [];
  if (agents.error) return <ProblemAlert error={agents.error} action="Loading the capture agents" />;
  if (items.length === 0) return <p className="muted">No capture agent has registered for this rig.</p>;
  return (
    <div>
      <h3>Capture agents</h3>
      <Field label="Trial to record into (id)" inputMode="numeric" value={trial} onChange={(e) => setTrial(e.target.value)} />
      <table>
        <thead><tr><th>Agent</th><th>Online</th><th>Status</th><th>Cameras</th><th>Recording</th><th></th></tr></thead>
        <tbody>
          {items.map((a) => {
            const s = a.state as AgentState;
            return (
              <tr key={a.id}>
                <td>{a.name} <span className="muted">{a.version}</span></td><td>{a.online ? "yes" : "no"}</td>
                <td>{s.status ?? "—"}{s.message ? `: ${s.message}` : ""}</td>
                <td>{(s.cameras ?? []).map((c) => `${c.name}${c.ok ? "" : " (fault)"}`).join(", ")}</td>
                <td>{s.trial_id ? `trial ${s.trial_id}, ${s.frames_recorded ?? 0} frames` : "—"}</td>
                <td>
                  <button type="button" disabled={!trial || command.isPending} onClick={() => command.mutate({ agentId: a.id, action: "start" })}>Start recording</button>{" "}
                  <button type="button" disabled={command.isPending} onClick={() => command.mutate({ agentId: a.id, action: "stop" })}>Stop</button>
                </td>
              </tr>
            );
          })}
        </tbody>
      </table>
      <ProblemAlert error={command.error} action="Sending the command" />
    </div>
  );
}
