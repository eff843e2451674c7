/** Names for the generated schema's component types used across the pages. */
import type { components } from "./schema";

type Schemas = components["schemas"];
export type Me = Schemas["MeOut"];
export type Subject = Schemas["SubjectOut"];
export type SessionRecord = Schemas["SessionOut"];
export type Trial = Schemas["TrialOut"];
export type Job = Schemas["JobOut"];
export type Rig = Schemas["RigOut"];
export type Calibration = Schemas["CalibrationOut"];
export type User = Schemas["UserOut"];
export type ApiToken = Schemas["ApiTokenOut"];
export type TrialInputs = Schemas["TrialInputsOut"];

// The result documents (generated from api/schemas/documents.py).
export type TrialReportDocument = Schemas["TrialReportDocument"];
/** The report's errors of the markers or of the joint centres. */
export type ErrorsSection = Schemas["ErrorReport"];
export type ErrorStats = Schemas["ErrorStats"];
export type MarkerSet = Schemas["MarkerSetOut"];
export type CalibrationCoverage = Schemas["CalibrationCoverage"];
export type KinematicsDocument = Schemas["KinematicsDocument"];
export type SideSpatiotemporal = Schemas["SideSpatiotemporal"];
export type Stat = Schemas["Stat"];
export type CycleCurve = Schemas["CycleCurve"];
export type SideCurves = Schemas["SideCurves"];

// The session report (generated from api/schemas/reports.py).
export type SessionReport = Schemas["SessionReportOut"];
export type ReportTrial = Schemas["ReportTrial"];
export type ParameterRow = Schemas["ParameterRow"];
export type CurveSet = Schemas["CurveSet"];
export type ParameterDifference = Schemas["ParameterDifference"];
export type TrialQuality = Schemas["TrialQuality"];
