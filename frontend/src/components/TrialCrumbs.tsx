/**
 * The breadcrumbs of a trial's pages: Subjects › Subject <code> › Session of <date> › <trial> › (the trial link left
 * out on its own page).
 */
import { Link } from "react-router-dom";
import type { Trial } from "../api/types";

export function TrialCrumbs({ trial, trialLink = true }: { trial: Trial | undefined; trialLink?: boolean }) {
  if (!trial) return <p className="crumbs"><Link to="/subjects">Subjects</Link> ›</p>;
  return (
    <nav aria-label="Breadcrumbs" className="crumbs" data-testid="crumbs">
      <Link to="/subjects">Subjects</Link> › <Link to={`/subjects/${trial.subject_id}`}>Subject {trial.subject_code}</Link> ›{" "}
      <Link to={`/sessions/${trial.session_id}`}>Session of {trial.session_date}</Link> ›
      {trialLink && <> <Link to={`/trials/${trial.id}`}>{trial.name || `Trial ${trial.id}`}</Link> ›</>}
    </nav>
  );
}
