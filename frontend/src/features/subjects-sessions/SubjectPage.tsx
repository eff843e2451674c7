/**
 * One subject: edit it; its sessions (filter by condition and dates), their trend over time (given by the
 * page's route, `trend`) and a form for a new one.
 */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent, type ReactNode } from "react";
import { Link } from "react-router-dom";
import { api, unwrap } from "../../api/client";
import { asProblem, fieldErrors } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import type { Subject } from "../../api/types";
import { Field } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";
import { usePageTitle } from "../../components/pageTitle";
import { useUrlFilter } from "../../components/useUrlFilter";
import { numberFieldErrors, subjectBody, SubjectFields, subjectForm } from "./SubjectFields";

export function SubjectPage({ id: subjectId, trend }: { id: number; trend?: ReactNode }) {
  const [params, setFilter] = useUrlFilter();
  const subject = useQuery({
    queryKey: queryKeys.subject(subjectId),
    queryFn: async () => unwrap(await api.GET("/api/v1/subjects/{subject_id}", { params: { path: { subject_id: subjectId } } })),
  });
  const filter = { condition: params.get("condition") ?? "", date_from: params.get("from") ?? "", date_to: params.get("to") ?? "" };
  const sessions = useQuery({
    queryKey: queryKeys.sessionList(subjectId, filter),
    queryFn: async () => unwrap(await api.GET("/api/v1/sessions", { params: { query: {
      subject_id: subjectId, condition: filter.condition || undefined, date_from: filter.date_from || undefined,
      date_to: filter.date_to || undefined, limit: 200 } } })),
  });
  usePageTitle(subject.data && `Subject ${subject.data.code}`);
  if (subject.error) return <ProblemAlert error={subject.error} action="Loading the subject" />;
  if (!subject.data) return <p className="loading">Loading…</p>;
  return (
    <section>
      <p className="crumbs"><Link to="/subjects">Subjects</Link> ›</p>
      <h1>Subject {subject.data.code}</h1>
      <EditSubject subject={subject.data} />
      <h2>Sessions</h2>
      <div className="toolbar" role="search">
        <Field label="Condition contains" type="search" value={filter.condition} onChange={(e) => setFilter("condition", e.target.value)} />
        <Field label="From" type="date" value={filter.date_from} onChange={(e) => setFilter("from", e.target.value)} />
        <Field label="To" type="date" value={filter.date_to} onChange={(e) => setFilter("to", e.target.value)} />
      </div>
      <ProblemAlert error={sessions.error} action="Loading the sessions" />
      <table>
        <thead><tr><th>Date</th><th>Condition</th><th>Assistive device</th><th>Notes</th></tr></thead>
        <tbody>
          {sessions.data?.items.map((s) => (
            <tr key={s.id}>
              <td><Link to={`/sessions/${s.id}`}>{s.date}</Link></td><td>{s.condition || "—"}</td>
              <td>{s.assistive_device || "—"}</td><td>{s.notes}</td>
            </tr>
          ))}
          {sessions.data?.items.length === 0 && <tr><td colSpan={4}>No session matches.</td></tr>}
        </tbody>
      </table>
      {trend}
      <NewSession subjectId={subjectId} />
    </section>
  );
}

/** Every field of the subject, editable by the lab's users (the API refuses others). */
function EditSubject({ subject }: { subject: Subject }) {
  const queryClient = useQueryClient();
  const [form, setForm] = useState(() => subjectForm(subject));
  const save = useMutation({
    mutationFn: async () => unwrap(await api.PATCH("/api/v1/subjects/{subject_id}", {
      params: { path: { subject_id: subject.id } }, body: subjectBody(form) })),
    onSuccess: (data) => {
      queryClient.setQueryData(queryKeys.subject(subject.id), data);
      void queryClient.invalidateQueries({ queryKey: queryKeys.subjects() });
    },
  });
  const [local, setLocal] = useState<Record<string, string>>({});
  const errors = { ...(save.error ? fieldErrors(asProblem(save.error)) : {}), ...local };
  const submit = (event: FormEvent) => {
    event.preventDefault();
    const found = numberFieldErrors(form);
    setLocal(found);
    if (Object.keys(found).length === 0) save.mutate();
  };
  return (
    <form className="card" aria-label="Edit subject" noValidate onSubmit={submit}>
      <h2>Subject details</h2>
      <SubjectFields form={form} onChange={setForm} errors={errors} />
      {save.error && Object.keys(errors).length === 0 && <ProblemAlert error={save.error} action="Saving the subject" />}
      <button type="submit" disabled={save.isPending}>Save</button>
      {save.isSuccess && <span role="status"> Saved.</span>}
    </form>
  );
}

function NewSession({ subjectId }: { subjectId: number }) {
  const queryClient = useQueryClient();
  const [form, setForm] = useState({ date: new Date().toISOString().slice(0, 10), condition: "", assistive_device: "", notes: "" });
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/sessions", { body: { subject_id: subjectId, ...form } })),
    onSuccess: () => void queryClient.invalidateQueries({ queryKey: queryKeys.sessions(subjectId) }),
  });
  const errors = create.error ? fieldErrors(asProblem(create.error)) : {};
  const set = (key: keyof typeof form) => (e: { target: { value: string } }) => setForm({ ...form, [key]: e.target.value });
  return (
    <form className="card" aria-label="New session" noValidate onSubmit={(e: FormEvent) => { e.preventDefault(); create.mutate(); }}>
      <h2>New session</h2>
      <div className="grid">
        <Field label="Date" name="date" type="date" value={form.date} onChange={set("date")} error={errors.date} />
        <Field label="Condition" name="condition" value={form.condition} onChange={set("condition")} error={errors.condition} />
        <Field label="Assistive device" name="assistive_device" value={form.assistive_device} onChange={set("assistive_device")} error={errors.assistive_device} />
        <Field label="Notes" name="notes" value={form.notes} onChange={set("notes")} error={errors.notes} />
      </div>
      {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the session" />}
      <button type="submit" disabled={create.isPending}>Create session</button>
      {create.data && <p role="status">Session <Link to={`/sessions/${create.data.id}`}>{create.data.date}</Link> created.</p>}
    </form>
  );
}
