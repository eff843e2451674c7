/**
 * Every TanStack Query key of the front end: the queries, their invalidations and the cache writes all take
 * their key from here, so that the key a page reads and the key a mutation invalidates cannot drift apart.
 * A filtered list's key extends its owner's prefix (`trialList(sessionId, filter)` starts with
 * `trials(sessionId)`), and invalidating the prefix refetches every filter of that list.
 */

/** A list's filters as the page's query string holds them (empty string: no filter). */
export type ListFilter = Readonly<Record<string, string>>;

export const queryKeys = {
  me: () => ["me"] as const,
  /** The service's OpenAPI document (the process request's defaults). */
  openapi: () => ["openapi"] as const,

  users: () => ["users"] as const,
  labs: () => ["labs"] as const,
  tokens: () => ["tokens"] as const,
  detectorModels: () => ["detector-models"] as const,
  augmenterModels: () => ["augmenter-models"] as const,

  /** All the subject lists, whatever their filter. */
  subjects: () => ["subjects"] as const,
  subjectList: (code: string) => [...queryKeys.subjects(), code] as const,
  subject: (subjectId: number) => ["subject", subjectId] as const,

  /** A subject's session lists, whatever their filter. */
  sessions: (subjectId: number) => ["sessions", subjectId] as const,
  sessionList: (subjectId: number, filter: ListFilter) => [...queryKeys.sessions(subjectId), filter] as const,
  session: (sessionId: number) => ["session", sessionId] as const,

  /** A session's trial lists, whatever their filter. */
  trials: (sessionId: number) => ["trials", sessionId] as const,
  trialList: (sessionId: number, filter: ListFilter) => [...queryKeys.trials(sessionId), filter] as const,
  trial: (trialId: number) => ["trial", trialId] as const,
  trialInputs: (trialId: number) => ["inputs", trialId] as const,
  trialJobs: (trialId: number) => ["jobs", trialId] as const,

  /** Every session report and what is made of reports (a subject's trend): a change to one can change the others. */
  sessionReports: () => ["session-reports"] as const,
  /** A session's report, alone (`compareTo` null) or compared with another session of the subject. */
  sessionReport: (sessionId: number, compareTo: number | null) => [...queryKeys.sessionReports(), sessionId, compareTo] as const,
  /** A subject's sessions over time with the figures of their reports. */
  subjectTrend: (subjectId: number) => [...queryKeys.sessionReports(), "subject", subjectId] as const,

  markers: (trialId: number) => ["markers", trialId] as const,
  results: (trialId: number) => ["results", trialId] as const,
  report: (trialId: number) => ["report", trialId] as const,
  reportPlots: (trialId: number) => ["report-plots", trialId] as const,
  kinematics: (trialId: number) => ["kinematics", trialId] as const,
  viewer: (trialId: number) => ["viewer", trialId] as const,
  viewerPicks: (trialId: number) => ["viewer-picks", trialId] as const,

  rigs: () => ["rigs"] as const,
  rig: (rigId: number) => ["rig", rigId] as const,
  agents: (rigId: number) => ["agents", rigId] as const,
  /** A rig's calibrations. */
  calibrations: (rigId: number) => ["calibrations", rigId] as const,
  /** One calibration; `undefined` while the trial that names it loads (the query waits, `enabled`). */
  calibration: (calibrationId: number | undefined) => ["calibration", calibrationId] as const,
  calibrationReport: (calibrationId: number) => ["calibration-report", calibrationId] as const,
};
