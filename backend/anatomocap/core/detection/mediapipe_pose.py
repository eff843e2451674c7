"""MediaPipe Pose (BlazePose GHUM, the "full" landmark model) as the bundled detector: its models ship inside
the ``mediapipe==0.10.21`` wheel (``modules/pose_landmark/pose_landmark_full.tflite``), so it works on a fresh
machine with no download. 0.10.21 is the last release with this legacy solution and its models inside (later
wheels hold only the Tasks API, whose models are downloaded); it gives the same landmarks as 0.10.14 on the
pose2sim demo's 400 frames, at 22 instead of 37 ms a frame on one core (its newer XNNPACK; docs/benchmarks.md).

BlazePose returns 33 landmarks of one person per frame (Bazarevsky et al. 2020; the landmark list of
MediaPipe's ``PoseLandmark``); 23 of them are mapped to the wild keypoints (COCO-WholeBody names):
face (nose, eyes, ears), shoulders, elbows, wrists, hips, knees, ankles, heels, the foot index (tip of the
foot, taken as the big toe) and the index and pinky "#1 knuckles" (the MCP joints, COCO-WholeBody's
``forefinger1``/``pinky_finger1``). COCO-WholeBody's small toes have no BlazePose counterpart and stay
undetected. Confidence is BlazePose's landmark visibility (the likelihood of being visible in the image).

It sees one person: the legacy solution tracks the most prominent one from frame to frame (video mode).
Coordinates: MediaPipe's normalised x, y span the image edges (0 is the left edge of the first pixel); they
are converted to OpenCV's pixel convention (integer coordinates at pixel centres) by ``x·W − 0.5``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from anatomocap.core.detection.base import PersonKeypoints, keypoint_box

#: BlazePose landmark index → wild keypoint name.
BLAZEPOSE_TO_WILD: dict[int, str] = {
    0: "nose", 2: "left_eye", 5: "right_eye", 7: "left_ear", 8: "right_ear",
    11: "left_shoulder", 12: "right_shoulder", 13: "left_elbow", 14: "right_elbow", 15: "left_wrist",
    16: "right_wrist", 17: "left_pinky_finger1", 18: "right_pinky_finger1", 19: "left_forefinger1",
    20: "right_forefinger1", 23: "left_hip", 24: "right_hip", 25: "left_knee", 26: "right_knee",
    27: "left_ankle", 28: "right_ankle", 29: "left_heel", 30: "right_heel", 31: "left_big_toe",
    32: "right_big_toe",
}

#: The keypoints this backend returns, in order.
MEDIAPIPE_KEYPOINTS: tuple[str, ...] = tuple(BLAZEPOSE_TO_WILD.values())


class MediaPipePoseDetector:
    """MediaPipe Pose in video mode for one camera (feed its frames in order; one instance per camera).

    Args:
        min_detection_confidence: BlazePose's person-detection threshold.
        min_tracking_confidence: below it the person is detected anew in the next frame.
    """

    name = "mediapipe-pose-full"
    keypoint_names = MEDIAPIPE_KEYPOINTS
    batch_size = 1

    def __init__(self, *, min_detection_confidence: float = 0.5, min_tracking_confidence: float = 0.5) -> None:
        from mediapipe.python.solutions import pose

        self._pose = pose.Pose(static_image_mode=False, model_complexity=1, smooth_landmarks=True,
                               enable_segmentation=False, min_detection_confidence=min_detection_confidence,
                               min_tracking_confidence=min_tracking_confidence)
        self._indices = np.array(list(BLAZEPOSE_TO_WILD), dtype=int)

    def detect(self, frames_rgb: Sequence[np.ndarray]) -> list[PersonKeypoints]:
        """One result per frame: the tracked person (P = 1) or nobody (P = 0)."""
        return [self._detect_one(frame) for frame in frames_rgb]

    def _detect_one(self, frame_rgb: np.ndarray) -> PersonKeypoints:
        result = self._pose.process(np.ascontiguousarray(frame_rgb))
        if result.pose_landmarks is None:
            return PersonKeypoints.nobody(len(self.keypoint_names))
        height, width = frame_rgb.shape[:2]
        landmarks = result.pose_landmarks.landmark
        keypoints = np.array([[landmarks[i].x * width - 0.5, landmarks[i].y * height - 0.5,
                               np.clip(landmarks[i].visibility, 0.0, 1.0)] for i in self._indices], np.float32)
        score = float(np.mean(keypoints[:, 2]))
        return PersonKeypoints(boxes_px=keypoint_box(keypoints)[None], scores=np.array([score], np.float32),
                               keypoints=keypoints[None])

    def close(self) -> None:
        self._pose.close()
