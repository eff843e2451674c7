/**
 * Sign-in. Where to go next comes from the page that sent here (router state) or the link's `?next=` (a
 * page of this app only), so that a shared link, opened signed out, lands on its page after sign-in.
 */
import { useState, type FormEvent } from "react";
import { Navigate, useLocation, useNavigate } from "react-router-dom";
import { asProblem } from "../../api/problem";
import { useAuth } from "../../app/auth";
import { Field } from "../../components/Field";
import { usePageTitle } from "../../components/pageTitle";
import { ProblemAlert } from "../../components/ProblemAlert";

/** The page to open after sign-in: `next` when it is a path of this app (not `//host` or a URL), else the subjects. */
export function nextPage(stateFrom: string | undefined, search: string): string {
  const next = stateFrom ?? new URLSearchParams(search).get("next");
  return next && next.startsWith("/") && !next.startsWith("//") && !next.startsWith("/sign-in") ? next : "/subjects";
}

export function SignInPage() {
  const { me, signIn } = useAuth();
  const navigate = useNavigate();
  const location = useLocation();
  const [username, setUsername] = useState("");
  const [password, setPassword] = useState("");
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  const from = nextPage((location.state as { from?: string } | null)?.from, location.search);
  usePageTitle("Sign in");
  if (me) return <Navigate to={from} replace />;
  const submit = async (event: FormEvent) => {
    event.preventDefault();
    setBusy(true);
    setError(null);
    try {
      await signIn(username, password);
      navigate(from, { replace: true });
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
    }
  };
  return (
    <main className="sign-in">
      <h1>anatomocap</h1>
      <p>Markerless motion capture of anatomical landmarks. Sign in with the account your lab gave you.</p>
      <form onSubmit={submit} aria-label="Sign in">
        <Field label="Username" name="username" autoComplete="username" value={username} required autoFocus
               onChange={(e) => setUsername(e.target.value)} />
        <Field label="Password" name="password" type="password" autoComplete="current-password" value={password}
               required onChange={(e) => setPassword(e.target.value)} />
        {error && asProblem(error).status === 401 ? (
          <div role="alert" className="problem">
            <strong>The username or the password is not right, or the account is deactivated.</strong>
            <div className="next-step">Check both and try again; your lab manager can reactivate an account.</div>
          </div>
        ) : <ProblemAlert error={error} action="Signing in" />}
        <button type="submit" disabled={busy}>{busy ? "Signing in…" : "Sign in"}</button>
      </form>
    </main>
  );
}
