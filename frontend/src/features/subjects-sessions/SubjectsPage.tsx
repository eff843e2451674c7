/** Subjects of the lab: search by code, create one (validation messages from the API beside each field). */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent } from "react";
import { Link, useSearchParams } from "react-router-dom";
import { api, unwrap } from "../../api/client";
import { asProblem, fieldErrors } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import { Field } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";
import { numberFieldErrors, subjectBody, SubjectFields, subjectForm } from "./SubjectFields";

export function SubjectsPage() {
  const [params, setParams] = useSearchParams();
  const code = params.get("code") ?? "";
  const subjects = useQuery({
    queryKey: queryKeys.subjectList(code),
    queryFn: async () => unwrap(await api.GET("/api/v1/subjects", { params: { query: { code: code || undefined, limit: 200 } } })),
  });
  return (
    <section>
      <h1>Subjects</h1>
      <div className="toolbar" role="search">
        <Field label="Search by code" type="search" name="code" value={code}
               onChange={(e) => setParams(e.target.value ? { code: e.target.value } : {}, { replace: true })} />
      </div>
      <ProblemAlert error={subjects.error} action="Loading the subjects" />
      <table>
        <thead><tr><th>Code</th><th>Sex</th><th>Height (m)</th><th>Mass (kg)</th><th>Born</th></tr></thead>
        <tbody>
          {subjects.data?.items.map((s) => (
            <tr key={s.id}>
              <td><Link to={`/subjects/${s.id}`}>{s.code}</Link></td>
              <td>{s.sex ?? "—"}</td><td>{s.height_m ?? "—"}</td><td>{s.mass_kg ?? "—"}</td><td>{s.birth_year ?? "—"}</td>
            </tr>
          ))}
          {subjects.data?.items.length === 0 && <tr><td colSpan={5}>No subject{code ? ` with “${code}” in its code` : " yet"}.</td></tr>}
        </tbody>
      </table>
      <NewSubject />
    </section>
  );
}

function NewSubject() {
  const queryClient = useQueryClient();
  const [form, setForm] = useState(subjectForm);
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/subjects", { body: subjectBody(form) })),
    onSuccess: () => {
      setForm(subjectForm());
      void queryClient.invalidateQueries({ queryKey: queryKeys.subjects() });
    },
  });
  const [local, setLocal] = useState<Record<string, string>>({});
  const errors = { ...(create.error ? fieldErrors(asProblem(create.error)) : {}), ...local };
  const submit = (event: FormEvent) => {
    event.preventDefault();
    const found = numberFieldErrors(form);
    setLocal(found);
    if (Object.keys(found).length > 0) {
      create.reset();
      return;
    }
    create.mutate();
  };
  return (
    <form className="card" onSubmit={submit} aria-label="New subject" noValidate>
      <h2>New subject</h2>
      <SubjectFields form={form} onChange={setForm} errors={errors} />
      {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the subject" />}
      {Object.keys(errors).length > 0 && <p role="alert" className="field-error">Correct the fields marked above.</p>}
      <button type="submit" disabled={create.isPending}>Create subject</button>
      {create.data && <p role="status">Subject <Link to={`/subjects/${create.data.id}`}>{create.data.code}</Link> created.</p>}
    </form>
  );
}
