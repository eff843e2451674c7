/** Ids in page links (`/trials/12`): validated before a page asks the API for them. */

/** A positive integer id from a route parameter (`/trials/12`), or null for anything else (`abc`, `1.5`). */
export function parseId(text: string | undefined): number | null {
  if (!text || !/^[1-9]\d{0,15}$/.test(text)) return null;
  const id = Number(text);
  return Number.isSafeInteger(id) ? id : null;
}
