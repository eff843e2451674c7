/**
 * The browser tab's title of a page: "Subject S-12 · anatomocap". A page sets its own (`usePageTitle`); the
 * route's default (`useDefaultTitle`, a layout effect, so that it runs before the page's own effect) covers a
 * page that sets none and the moment before a page's record has loaded.
 */
import { useEffect, useLayoutEffect } from "react";

export const APP_NAME = "anatomocap";

/** "what · anatomocap", or the app's name alone for an empty `what`. */
export function pageTitle(what: string | null | undefined): string {
  const text = what?.trim();
  return text ? `${text} · ${APP_NAME}` : APP_NAME;
}

/** Sets `document.title` to `pageTitle(what)` while the page shows `what` (leaves the route's title while `what` is not known yet). */
export function usePageTitle(what: string | null | undefined): void {
  useEffect(() => {
    if (what !== null && what !== undefined) document.title = pageTitle(what);
  }, [what]);
}

/** The route's title, set before any page's own (`usePageTitle`) so that the page's wins. */
export function useDefaultTitle(what: string): void {
  useLayoutEffect(() => {
    document.title = pageTitle(what);
  }, [what]);
}
