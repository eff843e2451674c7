/** A problem from the API (or the network, or a failed job), shown where the action that failed is. */
import { nextStep } from "../api/nextSteps";
import { asProblem } from "../api/problem";

/** The problem's stable type, apart from its message (for a report to the lab's support). */
function ProblemType({ type }: { type: string | undefined }) {
  if (!type) return null;
  return <div className="problem-type">Problem type: <code>{type}</code></div>;
}

export function ProblemAlert({ error, action }: { error: unknown; action?: string }) {
  if (!error) return null;
  const problem = asProblem(error);
  const next = nextStep(problem);
  return (
    <div role="alert" className="problem">
      <div><strong>{action ? `${action} failed: ` : ""}{problem.title}</strong></div>
      {problem.detail && problem.detail !== problem.title && <div className="problem-detail">{problem.detail}</div>}
      {next && <div className="next-step">{next}</div>}
      <ProblemType type={problem.type} />
    </div>
  );
}
