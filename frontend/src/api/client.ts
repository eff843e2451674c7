/** The typed API client (generated types in ./schema.d.ts; `bash scripts/gen-api-client` remakes them). */
import createClient, { type Middleware } from "openapi-fetch";
import { ApiError, isProblem, type Problem } from "./problem";
import type { paths } from "./schema";

export const API_BASE = "/api/v1";
const CSRF_KEY = "anatomocap.csrf";
const UNSAFE = new Set(["POST", "PUT", "PATCH", "DELETE"]);

/** The session's CSRF token (from login or `GET /auth/me`), kept for this tab; sent on unsafe methods. */
export const csrf = {
  get: (): string | null => sessionStorage.getItem(CSRF_KEY),
  set: (token: string | null) =>
    token === null ? sessionStorage.removeItem(CSRF_KEY) : sessionStorage.setItem(CSRF_KEY, token),
};

export function authHeaders(method: string): Record<string, string> {
  const token = csrf.get();
  return UNSAFE.has(method.toUpperCase()) && token ? { "X-CSRF-Token": token } : {};
}

const csrfMiddleware: Middleware = {
  onRequest({ request }) {
    for (const [name, value] of Object.entries(authHeaders(request.method))) request.headers.set(name, value);
    return request;
  },
};

// The generated paths include the /api/v1 prefix.
export const api = createClient<paths>({ baseUrl: "", credentials: "same-origin" });
api.use(csrfMiddleware);

/** The problem an error answer carries (or one made from its status). */
export async function problemOf(response: Response, body?: unknown): Promise<Problem> {
  let document = body;
  if (document === undefined) {
    try {
      document = await response.clone().json();
    } catch {
      document = undefined;
    }
  }
  if (isProblem(document)) return document;
  return { type: "http-error", title: response.statusText || "Error", status: response.status,
           detail: `the service answered ${response.status} ${response.statusText}` };
}

/** The data of an openapi-fetch result, or an `ApiError` with the problem document. */
export async function unwrap<T>(result: { data?: T; error?: unknown; response: Response }): Promise<T> {
  if (result.error !== undefined || !result.response.ok) {
    throw new ApiError(await problemOf(result.response, result.error));
  }
  return result.data as T;
}

/** A raw request under /api/v1 (files, binary uploads) with the session's headers; throws `ApiError`. */
export async function request(path: string, init: RequestInit = {}): Promise<Response> {
  const method = (init.method ?? "GET").toUpperCase();
  const headers = new Headers(init.headers);
  for (const [name, value] of Object.entries(authHeaders(method))) headers.set(name, value);
  const response = await fetch(`${API_BASE}${path}`, { ...init, method, headers, credentials: "same-origin" });
  if (!response.ok) throw new ApiError(await problemOf(response));
  return response;
}
