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
