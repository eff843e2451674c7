/**
 * Validation messages for people: pydantic's "Input should be less than 3" for a height of 172 becomes
 * "Height is in metres: between 0.3 and 3 m". The one place where the API's field issues are worded for the
 * page (`fieldErrors` calls it); fields not named here get their name from the field ("birth_year" → "Birth
 * year") and the constraint from the issue's `ctx`.
 */

interface FieldWords {
  /** The field's name in a sentence. */
  name: string;
  /** The unit in words and its symbol, for numbers. */
  unit?: { words: string; symbol: string };
  /** The accepted range (exclusive or inclusive, as the API's schema has it), for the sentence. */
  range?: [number, number];
}

/**
 * Ranges as the API's schemas set them (`backend/anatomocap/api/schemas/subjects.py`: HeightM, MassKg,
 * BirthYear, no year in the future); `tests/api/test_field_messages.py` fails when they differ.
 */
const FIELDS: Record<string, FieldWords> = {
  height_m: { name: "Height", unit: { words: "metres", symbol: "m" }, range: [0.3, 3] },
  mass_kg: { name: "Mass", unit: { words: "kilograms", symbol: "kg" }, range: [1, 500] },
  birth_year: { name: "Birth year", range: [1900, new Date().getFullYear()] },
  code: { name: "Code" },
  rig_id: { name: "Rig" },
  username: { name: "Username" },
};

export interface IssueForWords {
  field: string;
  msg: string;
  type?: string;
  ctx?: Record<string, unknown>;
}

const RANGE_TYPES = new Set(["greater_than", "greater_than_equal", "less_than", "less_than_equal"]);
const BOUND_WORDS: Record<string, string> = { gt: "more than", ge: "at least", lt: "less than", le: "at most" };

function wordsOf(field: string): FieldWords {
  const known = FIELDS[field];
  if (known) return known;
  const plain = field.replace(/_(m|kg|s|mm|deg|px)$/, "").replaceAll("_", " ");
  return { name: plain.charAt(0).toUpperCase() + plain.slice(1) };
}

/** A measurement in a sentence, with its unit: "height_m" → "height (m)". */
export function measurementWords(field: string): string {
  const words = wordsOf(field);
  return `${words.name.toLowerCase()}${words.unit ? ` (${words.unit.symbol})` : ""}`;
}

/** One issue of a 422 `validation-error` as a sentence naming the field, its unit and its range. */
export function issueWords(issue: IssueForWords): string {
  const field = issue.field.split(".").pop() ?? issue.field;
  const words = wordsOf(field);
  const ctx = issue.ctx ?? {};
  const unit = words.unit ? ` ${words.unit.symbol}` : "";
  const type = issue.type ?? "";
  if (RANGE_TYPES.has(type)) {
    const lead = words.unit ? `${words.name} is in ${words.unit.words}` : words.name;
    if (words.range) return `${lead}: between ${words.range[0]} and ${words.range[1]}${unit}.`;
    const bound = Object.entries(ctx).find(([key]) => key in BOUND_WORDS);
    if (bound) return `${lead}: ${BOUND_WORDS[bound[0]]} ${String(bound[1])}${unit}.`;
  }
  switch (type) {
    case "missing": return `${words.name} is needed.`;
    case "string_too_short": return Number(ctx.min_length) <= 1 ? `${words.name} cannot be empty.` : `${words.name} needs at least ${String(ctx.min_length)} characters.`;
    case "string_too_long": return `${words.name} is too long: at most ${String(ctx.max_length)} characters.`;
    case "string_pattern_mismatch": return `${words.name} may hold letters, digits, “.”, “_” and “-” only, starting with a letter or digit.`;
    case "float_parsing": case "float_type": case "int_parsing": case "int_type": case "int_from_float":
      return `${words.name} must be a${type.startsWith("int") ? " whole" : ""} number${words.unit ? ` in ${words.unit.words}` : ""}.`;
    case "date_from_datetime_parsing": case "date_parsing": case "date_type": return `${words.name} must be a date (year, month, day).`;
    case "enum": case "literal_error": return `${words.name}: choose one of ${String(ctx.expected ?? "the options offered")}.`;
    case "value_error": return `${words.name}: ${String(ctx.error ?? issue.msg).replace(/^Value error, /, "")}.`;
    default: return `${words.name}: ${issue.msg}`;
  }
}
