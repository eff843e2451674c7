/** What a page shows instead of itself: a link naming no record (`/trials/abc`), or a role that cannot use it. */
import type { ReactNode } from "react";
import { Link } from "react-router-dom";
import { useAuth } from "../app/auth";
import type { Me } from "../api/types";

/** `/trials/abc/review`: the part of the link that is not an id, and where to go instead. */
export function BadId({ what, text }: { what: string; text: string | undefined }) {
  return (
    <section role="alert" className="problem page-error">
      <h1>No such {what}</h1>
      <p>“{text}” in this link is not a {what} number (a positive whole number, as in /{what}s/12).</p>
      <p><Link to="/subjects">Go to the subjects</Link></p>
    </section>
  );
}

export type Role = Me["role"];

const ROLE_NAMES: Record<string, string> = { admin: "administrators", lab_manager: "lab managers", clinician: "clinicians" };

/** The page for the roles that can use it; for the others, a plain note of who can (nothing that would fail). */
export function RequireRole({ roles, page, children }: { roles: Role[]; page: string; children: ReactNode }) {
  const { me } = useAuth();
  if (me && roles.includes(me.role)) return <>{children}</>;
  return (
    <section className="card" aria-label="Not available">
      <h1>{page}</h1>
      <p role="status">This page is for {roles.map((r) => ROLE_NAMES[r] ?? r).join(" and ")}; you are signed in as a {me?.role.replace("_", " ")}.
        Ask a lab manager of your lab if you need a change here.</p>
      <p><Link to="/subjects">Go to the subjects</Link></p>
    </section>
  );
}
