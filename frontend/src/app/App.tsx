/** Routes: the trial, frame and camera of a review are in its URL (`/trials/12/review?frame=40&camera=cam03`). */
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { BrowserRouter, Navigate, NavLink, Outlet, Route, Routes, useLocation } from "react-router-dom";
import { AdminPage } from "../features/admin/AdminPage";
import { SignInPage } from "../features/auth/SignInPage";
import { CalibrationPage } from "../features/calibration/CalibrationPage";
import { RigsPage } from "../features/calibration/RigsPage";
import { SessionPage } from "../features/subjects-sessions/SessionPage";
import { SubjectPage } from "../features/subjects-sessions/SubjectPage";
import { SubjectsPage } from "../features/subjects-sessions/SubjectsPage";
import { TrialPage } from "../features/subjects-sessions/TrialPage";
import { ReviewPage } from "../features/trial-review/ReviewPage";
import { AuthProvider, isManager, useAuth } from "./auth";

const queryClient = new QueryClient({
  defaultOptions: { queries: { retry: (count, error) => count < 2 && !("problem" in (error as object)), staleTime: 5_000 } },
});

function Layout() {
  const { me, loading, signOut } = useAuth();
  const location = useLocation();
  if (loading) return <p className="loading">Loading…</p>;
  if (!me) return <Navigate to="/sign-in" replace state={{ from: location.pathname + location.search }} />;
  return (
    <div className="shell">
      <a className="skip-link" href="#main">Skip to content</a>
      <header className="topbar">
        <span className="brand">anatomocap</span>
        <nav aria-label="Main">
          <NavLink to="/subjects">Subjects</NavLink>
          {isManager(me) && <NavLink to="/rigs">Rigs &amp; calibrations</NavLink>}
          {isManager(me) && <NavLink to="/admin">Admin</NavLink>}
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

export function App() {
  return (
    <QueryClientProvider client={queryClient}>
      <AuthProvider>
        <BrowserRouter>
          <Routes>
            <Route path="/sign-in" element={<SignInPage />} />
            <Route element={<Layout />}>
              <Route index element={<Navigate to="/subjects" replace />} />
              <Route path="/subjects" element={<SubjectsPage />} />
              <Route path="/subjects/:subjectId" element={<SubjectPage />} />
              <Route path="/sessions/:sessionId" element={<SessionPage />} />
              <Route path="/trials/:trialId" element={<TrialPage />} />
              <Route path="/trials/:trialId/review" element={<ReviewPage />} />
              <Route path="/rigs" element={<RigsPage />} />
              <Route path="/calibrations/:calibrationId" element={<CalibrationPage />} />
              <Route path="/admin" element={<AdminPage />} />
              <Route path="*" element={<p>There is no page here. <NavLink to="/subjects">Go to the subjects</NavLink>.</p>} />
            </Route>
          </Routes>
        </BrowserRouter>
      </AuthProvider>
    </QueryClientProvider>
  );
}
