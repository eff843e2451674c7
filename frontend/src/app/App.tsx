/** Routes: the trial, frame and camera of a review are in its URL (`/trials/12/review?frame=40&camera=cam03`). */
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import type { ComponentType, ReactNode } from "react";
import { BrowserRouter, Navigate, NavLink, Outlet, Route, Routes, useLocation, useParams } from "react-router-dom";
import { ErrorBoundary } from "../components/ErrorBoundary";
import { BadId, RequireRole } from "../components/PageGuards";
import { useDefaultTitle } from "../components/pageTitle";
import { AdminPage } from "../features/admin/AdminPage";
import { KinematicsPage } from "../features/kinematics/KinematicsPage";
import { SessionReport } from "../features/reports/SessionReport";
import { SubjectTrend } from "../features/reports/SubjectTrend";
import { SignInPage } from "../features/auth/SignInPage";
import { CalibrationPage } from "../features/calibration/CalibrationPage";
import { RigsPage } from "../features/calibration/RigsPage";
import { SessionPage } from "../features/subjects-sessions/SessionPage";
import { SubjectPage } from "../features/subjects-sessions/SubjectPage";
import { SubjectsPage } from "../features/subjects-sessions/SubjectsPage";
import { TrialPage } from "../features/subjects-sessions/TrialPage";
import { ReviewPage } from "../features/trial-review/ReviewPage";
import { AuthProvider, isManager, useAuth } from "./auth";
import { navSection, type NavSection } from "./navSection";
import { parseId } from "./routeIds";

const queryClient = new QueryClient({
  defaultOptions: { queries: { retry: (count, error) => count < 2 && !("problem" in (error as object)), staleTime: 5_000 } },
});

/** A page in its own error boundary (reset when the address changes), titled `title` until it titles itself. */
function Page({ name, title, children }: { name: string; title: string; children: ReactNode }) {
  const location = useLocation();
  useDefaultTitle(title);
  return <ErrorBoundary key={location.pathname} page={name}>{children}</ErrorBoundary>;
}

/** A page of one record: the link's id checked first (`/trials/abc` names no trial). */
function RecordPage({ param, what, title, page: Inner }: { param: string; what: string; title: string; page: ComponentType<{ id: number }> }) {
  const text = useParams()[param];
  const id = parseId(text);
  return <Page name={what} title={id === null ? `No such ${what}` : `${title} ${id}`}>{id === null ? <BadId what={what} text={text} /> : <Inner key={id} id={id} />}</Page>;
}

/** A session's page with its gait report (the report is its own feature). */
function SessionWithReport({ id }: { id: number }) {
  return <SessionPage id={id} report={(session) => <SessionReport session={session} />} />;
}

/** A subject's page with its sessions' trend over time. */
function SubjectWithTrend({ id }: { id: number }) {
  return <SubjectPage id={id} trend={<SubjectTrend subjectId={id} />} />;
}

const MANAGERS = ["admin", "lab_manager"] as const;

/** A main navigation item, highlighted on its own page and on the pages under it (`navSection`). */
function SectionLink({ to, section, children }: { to: string; section: NavSection; children: ReactNode }) {
  const { pathname } = useLocation();
  return <NavLink to={to} className={({ isActive }) => (isActive || navSection(pathname) === section ? "active" : undefined)}>{children}</NavLink>;
}

function Layout() {
  const { me, loading, signOut } = useAuth();
  const location = useLocation();
  if (loading) return <p className="loading">Loading…</p>;
  if (!me) {
    const from = location.pathname + location.search;
    return <Navigate to={`/sign-in?next=${encodeURIComponent(from)}`} replace state={{ from }} />;
  }
  return (
    <div className="shell">
      <a className="skip-link" href="#main">Skip to content</a>
      <header className="topbar">
        <span className="brand">anatomocap</span>
        <nav aria-label="Main">
          <SectionLink to="/subjects" section="subjects">Subjects</SectionLink>
          {isManager(me) && <SectionLink to="/rigs" section="rigs">Rigs &amp; calibrations</SectionLink>}
          <SectionLink to="/admin" section="admin">{isManager(me) ? "Admin" : "My API tokens"}</SectionLink>
        </nav>
        <span className="who">{me.username} · {me.role.replace("_", " ")}{me.lab_name ? ` · ${me.lab_name}` : ""}</span>
        <button type="button" onClick={() => void signOut()}>Sign out</button>
      </header>
      <main id="main" tabIndex={-1}>
        <Outlet />
      </main>
    </div>
  );
}

function NoPage() {
  useDefaultTitle("No such page");
  return <p>There is no page here. <NavLink to="/subjects">Go to the subjects</NavLink>.</p>;
}

export function App() {
  return (
    <QueryClientProvider client={queryClient}>
      <AuthProvider>
        <BrowserRouter>
          <Routes>
            <Route path="/sign-in" element={<SignInPage />} />
            <Route element={<Layout />}>
              <Route index element={<Navigate to="/subjects" replace />} />
              <Route path="/subjects" element={<Page name="subjects" title="Subjects"><SubjectsPage /></Page>} />
              <Route path="/subjects/:subjectId" element={<RecordPage param="subjectId" what="subject" title="Subject" page={SubjectWithTrend} />} />
              <Route path="/sessions/:sessionId" element={<RecordPage param="sessionId" what="session" title="Session" page={SessionWithReport} />} />
              <Route path="/trials/:trialId" element={<RecordPage param="trialId" what="trial" title="Trial" page={TrialPage} />} />
              <Route path="/trials/:trialId/review" element={<RecordPage param="trialId" what="trial" title="Review of trial" page={ReviewPage} />} />
              <Route path="/trials/:trialId/kinematics" element={<RecordPage param="trialId" what="trial" title="Joint kinematics of trial" page={KinematicsPage} />} />
              <Route path="/rigs" element={<Page name="rigs" title="Rigs & calibrations"><RequireRole roles={[...MANAGERS]} page="Rigs & calibrations"><RigsPage /></RequireRole></Page>} />
              <Route path="/calibrations/:calibrationId" element={<RecordPage param="calibrationId" what="calibration" title="Calibration" page={CalibrationPage} />} />
              <Route path="/admin" element={<Page name="administration" title="Administration"><AdminPage /></Page>} />
              <Route path="*" element={<NoPage />} />
            </Route>
          </Routes>
        </BrowserRouter>
      </AuthProvider>
    </QueryClientProvider>
  );
}
