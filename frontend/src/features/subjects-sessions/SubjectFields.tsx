/**
 * The subject's six fields, as the new-subject and the edit-subject forms show them: the form's text, the
 * request body made from it (numbers parsed, empty as null) and the check of number fields before sending.
 */
import type { Subject } from "../../api/types";
import { Field, Select } from "../../components/Field";

const SEX_OPTIONS = [
  { value: "", label: "not given" }, { value: "female", label: "female" }, { value: "male", label: "male" },
  { value: "other", label: "other" },
];

/** The fields as typed (numbers as text, so that "1,72" or "seventy" can be told apart from a number). */
export interface SubjectForm {
  code: string;
  sex: string;
  height_m: string;
  mass_kg: string;
  birth_year: string;
  notes: string;
}

const text = (value: number | string | null | undefined) => (value === null || value === undefined ? "" : String(value));

/** The form of a subject, or an empty one. */
export function subjectForm(subject?: Subject): SubjectForm {
  return { code: text(subject?.code), sex: text(subject?.sex), height_m: text(subject?.height_m),
           mass_kg: text(subject?.mass_kg), birth_year: text(subject?.birth_year), notes: text(subject?.notes) };
}

function numberOrNull(value: string): number | null {
  return value.trim() === "" ? null : Number(value.trim().replace(",", "."));
}

/** The request body of the form (the create and the update requests take the same fields). */
export function subjectBody(form: SubjectForm) {
  return { code: form.code, sex: (form.sex || null) as never, height_m: numberOrNull(form.height_m),
           mass_kg: numberOrNull(form.mass_kg), birth_year: numberOrNull(form.birth_year), notes: form.notes };
}

const NUMBER_FIELDS = { height_m: "a height in metres, e.g. 1.72", mass_kg: "a mass in kilograms, e.g. 70.5", birth_year: "a year, e.g. 1984" } as const;

/** Messages for number fields whose text is not a number ("seventy"), checked before anything is sent. */
export function numberFieldErrors(form: SubjectForm): Record<string, string> {
  const out: Record<string, string> = {};
  for (const [key, example] of Object.entries(NUMBER_FIELDS)) {
    const value = form[key as keyof typeof NUMBER_FIELDS];
    if (!Number.isFinite(numberOrNull(value) ?? 0)) out[key] = `“${value.trim()}” is not a number: enter ${example}`;
  }
  return out;
}

/** The six fields, each with its message from `errors` (by field name) underneath. */
export function SubjectFields({ form, onChange, errors }: { form: SubjectForm; onChange: (form: SubjectForm) => void; errors: Record<string, string> }) {
  const set = (key: keyof SubjectForm) => (e: { target: { value: string } }) => onChange({ ...form, [key]: e.target.value });
  return (
    <div className="grid">
      <Field label="Code (pseudonymous)" name="code" value={form.code} onChange={set("code")} error={errors.code} />
      <Select label="Sex" name="sex" value={form.sex} onChange={(v) => onChange({ ...form, sex: v })} options={SEX_OPTIONS} error={errors.sex} />
      <Field label="Height (m)" name="height_m" inputMode="decimal" value={form.height_m} onChange={set("height_m")} error={errors.height_m} />
      <Field label="Mass (kg)" name="mass_kg" inputMode="decimal" value={form.mass_kg} onChange={set("mass_kg")} error={errors.mass_kg} />
      <Field label="Birth year" name="birth_year" inputMode="numeric" value={form.birth_year} onChange={set("birth_year")} error={errors.birth_year} />
      <Field label="Notes" name="notes" value={form.notes} onChange={set("notes")} error={errors.notes} />
    </div>
  );
}
