import { useState, type FormEvent } from "react";
import { Navigate, useLocation, useNavigate } from "react-router-dom";
import { useAuth } from "../../app/auth";
import { Field } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";

export function SignInPage() {
  const { me, signIn } = useAuth();
  const navigate = useNavigate();
  const location = useLocation();
  const [username, setUsername] = useState("");
  const [password, setPassword] = useState("");
  const [error, setError] = useState<unknown>(null);
  const [busy, setBusy] = useState(false);
  const from = (location.state as { from?: string } | null)?.from ?? "/subjects";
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
        <ProblemAlert error={error} action="Sign-in" />
        <button type="submit" disabled={busy}>{busy ? "Signing in…" : "Sign in"}</button>
      </form>
    </main>
  );
}
