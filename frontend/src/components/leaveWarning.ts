/**
 * A warning when the tab is closed or reloaded while `active` (an upload under way): the browser's own
 * "Leave site?" dialog (browsers show their own words, not the page's). A resumable upload can be resumed
 * after a reload, but the user should choose that knowingly.
 */
import { useEffect } from "react";

export function useLeaveWarning(active: boolean): void {
  useEffect(() => {
    if (!active) return;
    const warn = (event: BeforeUnloadEvent) => {
      event.preventDefault();
      // Older Chromium shows the dialog only when returnValue is set.
      event.returnValue = "";
    };
    window.addEventListener("beforeunload", warn);
    return () => window.removeEventListener("beforeunload", warn);
  }, [active]);
}
