/** A problem from the API (or the network), shown where the action that failed is. */
import { asProblem } from "../api/problem";

const NEXT_STEPS: Record<string, string> = {
  "network-error": "Check the connection; nothing was lost — try again.",
  "not-authenticated": "Sign in again.",
  "session-expired": "Sign in again.",
  "content-too-large": "Choose a smaller file, or split the recording.",
  "unsupported-media-type": "Choose a file of the kind asked for.",
  "results-invalidated": "An input was replaced: process the trial again.",
  "not-processed": "Process the trial first.",
  "invalid-video": "Choose this camera’s own recording: a video OpenCV/FFmpeg reads (H.264, VP9, MJPEG…), at the camera’s calibrated image size, with the same frame count and rate as the other cameras.",
  "invalid-file": "Choose a file of the kind named above.",
  "missing-inputs": "Upload the 2D detections (.npz) or one video per camera above, then process the trial.",
};

/** The problem's stable type, apart from its message (for a report to the lab's support). */
export function ProblemType({ type }: { type: string | undefined }) {
  if (!type) return null;
  return <div className="problem-type">Problem type: <code>{type}</code></div>;
}

export function ProblemAlert({ error, action }: { error: unknown; action?: string }) {
  if (!error) return null;
  const problem = asProblem(error);
  const next = NEXT_STEPS[problem.type];
  return (
    <div role="alert" className="problem">
      <div><strong>{action ? `${action} failed: ` : ""}{problem.title}</strong></div>
      {problem.detail && problem.detail !== problem.title && <div className="problem-detail">{problem.detail}</div>}
      {next && <div className="next-step">{next}</div>}
      <ProblemType type={problem.type} />
    </div>
  );
}
