/** Administration: users and roles of the lab, labs (administrators), personal API tokens, detector models. */
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState, type FormEvent } from "react";
import { api, unwrap } from "../../api/client";
import { asProblem, fieldErrors } from "../../api/problem";
import { queryKeys } from "../../api/queryKeys";
import { Field, Select } from "../../components/Field";
import { ProblemAlert } from "../../components/ProblemAlert";
import { isManager, useAuth } from "../../app/auth";
import { DetectorModels } from "./DetectorModels";

const ROLES = ["clinician", "lab_manager", "admin"];

export function AdminPage() {
  const { me } = useAuth();
  if (!isManager(me)) {
    return (
      <section>
        <h1>My API tokens</h1>
        <p className="muted" role="status">Users, roles and detector models are managed by your lab’s managers; here you manage your own API tokens.</p>
        <Tokens />
      </section>
    );
  }
  return (
    <section>
      <h1>Administration</h1>
      <div className="columns">
        <Users />
        <Tokens />
      </div>
      {me?.role === "admin" && <Labs />}
      <DetectorModels />
    </section>
  );
}

/** The lab a new user of `role` goes to by default: none for an admin; else the signed-in user's lab, or the first. */
function defaultLab(role: string, myLab: number | null, labs: { id: number }[]): string {
  if (role === "admin") return "";
  return String(myLab ?? labs[0]?.id ?? "");
}

function Users() {
  const queryClient = useQueryClient();
  const users = useQuery({ queryKey: queryKeys.users(), queryFn: async () => unwrap(await api.GET("/api/v1/users", { params: { query: { limit: 200 } } })) });
  const labs = useQuery({ queryKey: queryKeys.labs(), queryFn: async () => unwrap(await api.GET("/api/v1/labs", { params: { query: { limit: 200 } } })) });
  const { me } = useAuth();
  const [form, setForm] = useState({ username: "", password: "", role: "clinician", lab_id: null as string | null });
  const labId = form.lab_id ?? defaultLab(form.role, me?.lab_id ?? null, labs.data?.items ?? []);
  const [created, setCreated] = useState<string | null>(null);
  const [changed, setChanged] = useState<string | null>(null);
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/users", { body: {
      username: form.username, password: form.password, role: form.role as never,
      lab_id: labId ? Number(labId) : null } })),
    onMutate: () => setCreated(null),
    onSuccess: (user) => {
      setCreated(`User ${user.username} created (${user.role.replace("_", " ")}${user.lab_id !== null ? `, ${labName(user.lab_id)}` : ""}); they can sign in now.`);
      setForm({ username: "", password: "", role: "clinician", lab_id: null });
      void queryClient.invalidateQueries({ queryKey: queryKeys.users() });
    },
  });
  // Deactivating asks first (the user is signed out everywhere); activating does not.
  const [confirming, setConfirming] = useState<number | null>(null);
  const toggle = useMutation({
    mutationFn: async ({ id, active }: { id: number; active: boolean }) => unwrap(active
      ? await api.POST("/api/v1/users/{user_id}/deactivate", { params: { path: { user_id: id } } })
      : await api.POST("/api/v1/users/{user_id}/activate", { params: { path: { user_id: id } } })),
    onMutate: () => setChanged(null),
    onSuccess: (user) => {
      setChanged(`${user.username} is ${user.is_active ? "active again" : "deactivated: they can no longer sign in"}.`);
      void queryClient.invalidateQueries({ queryKey: queryKeys.users() });
    },
  });
  const errors = create.error ? fieldErrors(asProblem(create.error)) : {};
  const labName = (id: number | null) => labs.data?.items.find((l) => l.id === id)?.name ?? (id === null ? "—" : `lab ${id}`);
  return (
    <div className="card">
      <h2>Users and roles</h2>
      <ProblemAlert error={users.error} action="Loading the users" />
      <table>
        <thead><tr><th>User</th><th>Role</th><th>Lab</th><th>Active</th><th></th></tr></thead>
        <tbody>
          {users.data?.items.map((u) => (
            <tr key={u.id}>
              <td>{u.username}</td><td>{u.role.replace("_", " ")}</td><td>{labName(u.lab_id)}</td><td>{u.is_active ? "yes" : "no"}</td>
              <td>{u.id === me?.id
                ? <span className="muted">you</span>
                : confirming === u.id ? (
                  <span className="confirm" role="group" aria-label={`Confirm deactivating ${u.username}`}>
                    {u.username} will no longer be able to sign in.{" "}
                    <button type="button" className="danger" onClick={() => { setConfirming(null); toggle.mutate({ id: u.id, active: true }); }}>
                      Yes, deactivate {u.username}</button>{" "}
                    <button type="button" className="secondary" onClick={() => setConfirming(null)}>Cancel</button>
                  </span>
                ) : (
                  <button type="button" className="secondary" aria-label={`${u.is_active ? "Deactivate" : "Activate"} ${u.username}`}
                          onClick={() => (u.is_active ? setConfirming(u.id) : toggle.mutate({ id: u.id, active: false }))}>{u.is_active ? "Deactivate…" : "Activate"}</button>
                )}</td>
            </tr>
          ))}
        </tbody>
      </table>
      <ProblemAlert error={toggle.error} action="Changing the user" />
      {changed && <p role="status">{changed}</p>}
      <form aria-label="New user" noValidate onSubmit={(e: FormEvent) => { e.preventDefault(); create.mutate(); }}>
        <h3>New user</h3>
        <div className="grid">
          <Field label="Username" name="username" value={form.username} autoComplete="off" onChange={(e) => setForm({ ...form, username: e.target.value })} error={errors.username} />
          <Field label="Password (at least 8 characters, not a common one)" name="password" type="password" autoComplete="new-password" value={form.password}
                 onChange={(e) => setForm({ ...form, password: e.target.value })} error={errors.password} />
          <Select label="Role" name="role" value={form.role} onChange={(v) => setForm({ ...form, role: v, lab_id: null })}
                  options={ROLES.filter((r) => r !== "admin" || me?.role === "admin").map((r) => ({ value: r, label: r.replace("_", " ") }))} error={errors.role} />
          <Select label="Lab" name="lab_id" value={labId} onChange={(v) => setForm({ ...form, lab_id: v })} error={errors.lab_id}
                  options={[...(form.role === "admin" ? [{ value: "", label: "none (administrators see every lab)" }] : []),
                            ...(labs.data?.items ?? []).map((l) => ({ value: String(l.id), label: l.name }))]} />
        </div>
        {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the user" />}
        <button type="submit" disabled={create.isPending}>Create user</button>
        {created && <p role="status">{created}</p>}
      </form>
    </div>
  );
}

/** The labs, and a new one (administrators only: the API refuses others). */
function Labs() {
  const queryClient = useQueryClient();
  const labs = useQuery({ queryKey: queryKeys.labs(), queryFn: async () => unwrap(await api.GET("/api/v1/labs", { params: { query: { limit: 200 } } })) });
  const [name, setName] = useState("");
  const [created, setCreated] = useState<string | null>(null);
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/labs", { body: { name } })),
    onMutate: () => setCreated(null),
    onSuccess: (lab) => {
      setCreated(`Lab ${lab.name} created: add its lab manager in the new-user form above.`);
      setName("");
      void queryClient.invalidateQueries({ queryKey: queryKeys.labs() });
    },
  });
  const errors = create.error ? fieldErrors(asProblem(create.error)) : {};
  return (
    <div className="card">
      <h2>Labs</h2>
      <ul aria-label="Labs">{(labs.data?.items ?? []).map((l) => <li key={l.id}>{l.name}</li>)}</ul>
      <form aria-label="New lab" noValidate onSubmit={(e: FormEvent) => { e.preventDefault(); create.mutate(); }}>
        <div className="grid"><Field label="Name" name="name" value={name} autoComplete="off" onChange={(e) => setName(e.target.value)} error={errors.name} /></div>
        {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the lab" />}
        <button type="submit" disabled={create.isPending}>Create lab</button>
        {created && <p role="status">{created}</p>}
      </form>
    </div>
  );
}

function Tokens() {
  const queryClient = useQueryClient();
  const tokens = useQuery({ queryKey: queryKeys.tokens(), queryFn: async () => unwrap(await api.GET("/api/v1/auth/tokens", { params: { query: { limit: 200 } } })) });
  const [name, setName] = useState("");
  const [days, setDays] = useState("90");
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/auth/tokens", { body: { name, expires_in_days: Number(days) } })),
    onSuccess: () => {
      setName("");
      void queryClient.invalidateQueries({ queryKey: queryKeys.tokens() });
    },
  });
  const revoke = useMutation({
    mutationFn: async (id: number) => unwrap(await api.DELETE("/api/v1/auth/tokens/{token_id}", { params: { path: { token_id: id } } })),
    onSuccess: () => void queryClient.invalidateQueries({ queryKey: queryKeys.tokens() }),
  });
  const errors = create.error ? fieldErrors(asProblem(create.error)) : {};
  return (
    <div className="card">
      <h2>My API tokens</h2>
      <p className="muted">For scripts and external tools: send as <code>Authorization: Bearer …</code>.</p>
      <ProblemAlert error={tokens.error} action="Loading the tokens" />
      <table>
        <thead><tr><th>Name</th><th>Starts with</th><th>Expires</th><th>Last used</th><th></th></tr></thead>
        <tbody>
          {tokens.data?.items.filter((t) => t.kind === "personal").map((t) => (
            <tr key={t.id}>
              <td>{t.name}</td><td><code>{t.prefix}…</code></td><td>{new Date(t.expires_at).toLocaleDateString()}</td>
              <td>{t.last_used_at ? new Date(t.last_used_at).toLocaleString() : "never"}</td>
              <td><button type="button" onClick={() => revoke.mutate(t.id)}>Revoke</button></td>
            </tr>
          ))}
        </tbody>
      </table>
      <ProblemAlert error={revoke.error} action="Revoking the token" />
      <form aria-label="New API token" noValidate onSubmit={(e: FormEvent) => { e.preventDefault(); create.mutate(); }}>
        <div className="grid">
          <Field label="Token name" name="token-name" value={name} onChange={(e) => setName(e.target.value)} error={errors.name} />
          <Field label="Expires in (days)" name="expires_in_days" inputMode="numeric" value={days} onChange={(e) => setDays(e.target.value)} error={errors.expires_in_days} />
        </div>
        {create.error && Object.keys(errors).length === 0 && <ProblemAlert error={create.error} action="Creating the token" />}
        <button type="submit" disabled={create.isPending}>Create token</button>
      </form>
      {create.data && (
        <div role="status" className="secret">Copy this token now, it is not shown again: <code data-testid="new-token">{create.data.token}</code></div>
      )}
    </div>
  );
}
