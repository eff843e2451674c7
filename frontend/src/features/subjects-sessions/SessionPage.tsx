/**
 * One session: its report (given by the page's route, `report`), its trials (search by name, filter by status
 * and kind; a later job's failure shown beside the results it left) and a form for a new trial.
 */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent, type ReactNode } from "react";
import { Link, useNavigate } from "react-router-dom";
import { api, unwrap } from "../../api/client";
import { asProblem, fieldErrors } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import type { SessionRecord } from "../../api/types";
import { Field, Select } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";
import { usePageTitle } from "../../components/pageTitle";
import { useUrlFilter } from "../../components/useUrlFilter";
import { failureSentence, type FailureProblem } from "./processChoice";

const KINDS = ["static", "dynamic", "validation"];
const STATUSES = ["created", "ready", "processing", "processed", "failed"];

export function SessionPage({ id: sessionId, report }: { id: number; report?: (session: SessionRecord) => ReactNode }) {
  const [params, setFilter] = useUrlFilter();
  const filter = { name: params.get("name") ?? "", status: params.get("status") ?? "", kind: params.get("kind") ?? "" };
  const session = useQuery({
    queryKey: queryKeys.session(sessionId),
    queryFn: async () => unwrap(await api.GET("/api/v1/sessions/{session_id}", { params: { path: { session_id: sessionId } } })),
  });
  const trials = useQuery({
    queryKey: queryKeys.trialList(sessionId, filter),
    queryFn: async () => unwrap(await api.GET("/api/v1/trials", { params: { query: {
      session_id: sessionId, name: filter.name || undefined, status: (filter.status || undefined) as never,
      kind: (filter.kind || undefined) as never, limit: 200 } } })),
  });
  usePageTitle(session.data && `Session of ${session.data.date} · subject ${session.data.subject_code}`);
  if (session.error) return <ProblemAlert error={session.error} action="Loading the session" />;
  if (!session.data) return <p className="loading">Loading…</p>;
  return (
    <section>
      <p className="crumbs"><Link to="/subjects">Subjects</Link> › <Link to={`/subjects/${session.data.subject_id}`}>Subject {session.data.subject_code}</Link> ›</p>
      <h1>Session of {session.data.date}{session.data.condition ? ` — ${session.data.condition}` : ""}</h1>
      <p className="muted">Subject {session.data.subject_code}</p>
      {report?.(session.data)}
      <h2>Trials</h2>
      <div className="toolbar" role="search">
        <Field label="Name contains" type="search" value={filter.name} onChange={(e) => setFilter("name", e.target.value)} />
        <Select label="Status" value={filter.status} onChange={(v) => setFilter("status", v)}
                options={[{ value: "", label: "any" }, ...STATUSES.map((s) => ({ value: s, label: s }))]} />
        <Select label="Kind" value={filter.kind} onChange={(v) => setFilter("kind", v)}
                options={[{ value: "", label: "any" }, ...KINDS.map((s) => ({ value: s, label: s }))]} />
      </div>
      <ProblemAlert error={trials.error} action="Loading the trials" />
      <table>
        <thead><tr><th>Name</th><th>Kind</th><th>Status</th><th>Created</th><th></th></tr></thead>
        <tbody>
          {trials.data?.items.map((t) => (
            <tr key={t.id}>
              <td><Link to={`/trials/${t.id}`}>{t.name || `trial ${t.id}`}</Link></td><td>{t.kind}</td>
              <td>
                <span className={`status status-${t.status}`}>{t.status}</span>
                {t.latest_failure && <div className="field-error" data-testid="trial-failure">{failureSentence(t.latest_failure.stage, t.latest_failure.problem as FailureProblem | null)}</div>}
              </td>
              <td>{new Date(t.created_at).toLocaleString()}</td>
              <td>{t.status === "processed" && <Link to={`/trials/${t.id}/review`}>Review</Link>}</td>
            </tr>
          ))}
          {trials.data?.items.length === 0 && <tr><td colSpan={5}>No trial matches.</td></tr>}
        </tbody>
      </table>
      <NewTrial sessionId={sessionId} />
    </section>
  );
}

function NewTrial({ sessionId }: { sessionId: number }) {
  const queryClient = useQueryClient();
  const navigate = useNavigate();
  const rigs = useQuery({ queryKey: queryKeys.rigs(), queryFn: async () => unwrap(await api.GET("/api/v1/rigs", { params: { query: { limit: 200 } } })) });
  const [form, setForm] = useState({ name: "", kind: "dynamic", rig_id: "" });
  const rigId = form.rig_id || String(rigs.data?.items[0]?.id ?? "");
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/trials", {
      body: { session_id: sessionId, rig_id: Number(rigId), kind: form.kind as never, name: form.name, notes: "" } })),
    onSuccess: (trial) => {
      void queryClient.invalidateQueries({ queryKey: queryKeys.trials(sessionId) });
      navigate(`/trials/${trial.id}`);
    },
  });
  const errors = create.error ? fieldErrors(asProblem(create.error)) : {};
  return (
    <form className="card" aria-label="New trial" noValidate onSubmit={(e: FormEvent) => { e.preventDefault(); create.mutate(); }}>
      <h2>New trial</h2>
      <div className="grid">
        <Field label="Name" name="name" value={form.name} onChange={(e) => setForm({ ...form, name: e.target.value })} error={errors.name} />
        <Select label="Kind" name="kind" value={form.kind} onChange={(v) => setForm({ ...form, kind: v })}
                options={KINDS.map((k) => ({ value: k, label: k }))} error={errors.kind} />
        <Select label="Rig" name="rig_id" value={rigId} onChange={(v) => setForm({ ...form, rig_id: v })} error={errors.rig_id}
                options={(rigs.data?.items ?? []).map((r) => ({ value: String(r.id), label: `${r.name} (${r.cameras.length} cameras)` }))} />
      </div>
      {rigs.data?.items.length === 0 && <p>No rig yet: a lab manager adds one under “Rigs &amp; calibrations”.</p>}
      {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the trial" />}
      <button type="submit" disabled={create.isPending || !rigId}>Create trial</button>
    </form>
  );
}
