/** RFC 9457 problem documents from the API, and how the pages show them. */
import { issueWords } from "./fieldMessages";

export interface FieldIssue {
  loc?: (string | number)[];
  field: string;
  msg: string;
  type?: string;
  /** The constraint that failed (`{lt: 3}`, `{min_length: 1}`). */
  ctx?: Record<string, unknown>;
}

export interface Problem {
  type: string;
  title: string;
  status: number;
  detail: string;
  instance?: string;
  errors?: FieldIssue[];
  [member: string]: unknown;
}

/** A failed API call: the problem document (or one made up for a network failure). */
export class ApiError extends Error {
  readonly problem: Problem;

  constructor(problem: Problem) {
    super(problem.detail || problem.title);
    this.problem = problem;
  }

  get status(): number {
    return this.problem.status;
  }
}

export function isProblem(value: unknown): value is Problem {
  return typeof value === "object" && value !== null && "type" in value && "detail" in value;
}

/** A problem found in the browser before anything is sent (a file of the wrong kind or size). */
export function fileProblem(detail: string, type = "invalid-file"): Problem {
  return { type, title: type === "content-too-large" ? "The file is too large" : "This file cannot be used", status: 0, detail };
}

/** The problem of any failure: API problems as they are; network and other errors as `network-error`. */
export function asProblem(error: unknown): Problem {
  if (error instanceof ApiError) return error.problem;
  if (isProblem(error)) return error;
  const detail = error instanceof Error ? error.message : String(error);
  return { type: "network-error", title: "No answer from the service", status: 0,
           detail: `${detail} — check the connection and try again` };
}

/**
 * Validation messages by form field: the last element of each issue's `loc` (`["body", "height_m"]` →
 * `height_m`), or `field`, each worded for people (`issueWords`: the field's name, unit and range). Messages
 * for the same field are joined. Issues of the whole body go under "".
 */
export function fieldErrors(problem: Problem | null | undefined): Record<string, string> {
  const out: Record<string, string> = {};
  for (const issue of problem?.errors ?? []) {
    const last = issue.loc && issue.loc.length > 1 ? String(issue.loc[issue.loc.length - 1]) : issue.field;
    const key = last === "body" ? "" : last;
    const words = key ? issueWords({ ...issue, field: key }) : issue.msg;
    out[key] = out[key] ? `${out[key]} ${words}` : words;
  }
  return out;
}
