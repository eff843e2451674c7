/** Subjects of the lab: search by code, create one (validation messages from the API beside each field). */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent } from "react";
import { Link, useSearchParams } from "react-router-dom";
import { api, unwrap } from "../../api/client";
import { asProblem, fieldErrors } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import { Field, Select } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";

export const SEX_OPTIONS = [
  { value: "", label: "not given" }, { value: "female", label: "female" }, { value: "male", label: "male" },
  { value: "other", label: "other" },
];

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

export function numberOrNull(text: string): number | null {
  return text.trim() === "" ? null : Number(text.trim().replace(",", "."));
}

const NUMBER_FIELDS = { height_m: "a height in metres, e.g. 1.72", mass_kg: "a mass in kilograms, e.g. 70.5", birth_year: "a year, e.g. 1984" } as const;

/** Messages for number fields whose text is not a number ("seventy"), checked before anything is sent. */
export function numberFieldErrors(form: Record<keyof typeof NUMBER_FIELDS, string>): Record<string, string> {
  const out: Record<string, string> = {};
  for (const [key, example] of Object.entries(NUMBER_FIELDS)) {
    const value = numberOrNull(form[key as keyof typeof NUMBER_FIELDS]);
    if (value !== null && !Number.isFinite(value)) out[key] = `“${form[key as keyof typeof NUMBER_FIELDS].trim()}” is not a number: enter ${example}`;
  }
  return out;
}

function NewSubject() {
  const queryClient = useQueryClient();
  const [form, setForm] = useState({ code: "", sex: "", height_m: "", mass_kg: "", birth_year: "", notes: "" });
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/subjects", {
      body: { code: form.code, sex: (form.sex || null) as never, height_m: numberOrNull(form.height_m),
              mass_kg: numberOrNull(form.mass_kg), birth_year: numberOrNull(form.birth_year), notes: form.notes },
    })),
    onSuccess: () => {
      setForm({ code: "", sex: "", height_m: "", mass_kg: "", birth_year: "", notes: "" });
      void queryClient.invalidateQueries({ queryKey: queryKeys.subjects() });
    },
  });
  const [local, setLocal] = useState<Record<string, string>>({});
  const errors = { ...(create.error ? fieldErrors(asProblem(create.error)) : {}), ...local };
  const set = (key: keyof typeof form) => (e: { target: { value: string } }) => setForm({ ...form, [key]: e.target.value });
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
      <div className="grid">
        <Field label="Code (pseudonymous)" name="code" value={form.code} onChange={set("code")} error={errors.code} />
        <Select label="Sex" name="sex" value={form.sex} onChange={(v) => setForm({ ...form, sex: v })} options={SEX_OPTIONS} error={errors.sex} />
        <Field label="Height (m)" name="height_m" inputMode="decimal" value={form.height_m} onChange={set("height_m")} error={errors.height_m} />
        <Field label="Mass (kg)" name="mass_kg" inputMode="decimal" value={form.mass_kg} onChange={set("mass_kg")} error={errors.mass_kg} />
        <Field label="Birth year" name="birth_year" inputMode="numeric" value={form.birth_year} onChange={set("birth_year")} error={errors.birth_year} />
        <Field label="Notes" name="notes" value={form.notes} onChange={set("notes")} error={errors.notes} />
      </div>
      {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the subject" />}
      {Object.keys(errors).length > 0 && <p role="alert" className="field-error">Correct the fields marked above.</p>}
      <button type="submit" disabled={create.isPending}>Create subject</button>
      {create.data && <p role="status">Subject <Link to={`/subjects/${create.data.id}`}>{create.data.code}</Link> created.</p>}
    </form>
  );
}
