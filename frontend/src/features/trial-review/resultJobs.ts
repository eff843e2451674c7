/**
 * Which job each result on the review page comes from (``/results``' ``result_jobs``): each result is the
 * latest succeeded job's that produced it, so after a job that ran other stages or another method the
 * markers may not be the ones the report and its plots describe. The page then says which is which.
 */

export type ResultName = "markers" | "joint_centres" | "report" | "kinematics";

const LABELS: Record<ResultName, string> = {
  markers: "markers",
  joint_centres: "joint centres",
  report: "report and its plots",
  kinematics: "kinematics",
};
const ORDER: ResultName[] = ["markers", "joint_centres", "report", "kinematics"];

/** One sentence naming the job of each result, newest job first; null when all come from one job. */
export function resultJobsNote(jobs: Partial<Record<ResultName, number>> | null | undefined): string | null {
  if (!jobs) return null;
  const byJob = new Map<number, string[]>();
  for (const name of ORDER) {
    const job = jobs[name];
    if (job !== undefined) byJob.set(job, [...(byJob.get(job) ?? []), LABELS[name]]);
  }
  if (byJob.size < 2) return null;
  const parts = [...byJob.entries()].sort(([a], [b]) => b - a).map(([job, names]) => `the ${names.join(", ")} from job ${job}`);
  return `These results come from different jobs: ${parts.join("; ")}. A later job that ran other stages or another method leaves the earlier results in place; process the trial again for one consistent set.`;
}
