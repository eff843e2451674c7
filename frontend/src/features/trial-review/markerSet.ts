/**
 * Which marker set a result holds, for an honest label: the report's `marker_set` (issue 12) when it has
 * one; otherwise inferred from the marker names — COCO-WholeBody or BODY_25B keypoint names are wild
 * keypoints, not anatomical landmarks.
 */
import type { MarkerSet } from "../../api/types";

/** What the page says about a marker set: the report's `marker_set`, or one inferred (no per-marker sources). */
export type MarkerSetLabel = Omit<MarkerSet, "sources">;

const WILD_NAMES = new Set(["nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
  "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip", "left_knee", "right_knee",
  "left_ankle", "right_ankle", "left_big_toe", "right_big_toe", "left_heel", "right_heel",
  // BODY_25B names (Pose2Sim/OpenPose), which triangulated wild keypoints are given too.
  "Nose", "Neck", "RShoulder", "LShoulder", "RElbow", "LElbow", "RWrist", "LWrist", "RHip", "LHip", "RKnee", "LKnee",
  "RAnkle", "LAnkle", "RBigToe", "LBigToe", "RSmallToe", "LSmallToe", "RHeel", "LHeel", "REye", "LEye", "REar", "LEar"]);

export const KIND_LABELS: Record<MarkerSet["kind"], string> = {
  anatomical: "Detected anatomical markers",
  augmented: "Augmented anatomical markers",
  wild: "Wild keypoints (not anatomical markers)",
};

/** The marker set of a result: `declared` as the report gives it, else inferred from the names. */
export function markerSetOf(declared: MarkerSet | null | undefined, names: readonly string[],
                            metadata: Record<string, unknown> | undefined): MarkerSetLabel {
  if (declared) return declared;
  const wild = names.filter((n) => WILD_NAMES.has(n)).length;
  const detector = typeof metadata?.detector === "string" ? metadata.detector : null;
  if (wild > 0 && wild >= names.length / 2) {
    return { kind: "wild", detector: detector ?? "mediapipe", augmenter: null,
             reason: "These are the video detector's keypoints (COCO-WholeBody or BODY_25B names, MediaPipe Pose): joint landmarks of the skin surface, not the anatomical landmarks a marker-based system places; anatomical markers need the anatomical model or an augmenter." };
  }
  return { kind: "anatomical", detector: detector ?? "uploaded", augmenter: null,
           reason: detector ? `Anatomical markers detected by ${detector} and triangulated.`
             : "Anatomical markers triangulated from the uploaded 2D detections." };
}
