"""2D keypoint detection: the detector interface, its backends, and target-subject selection (ALGORITHMS.md §7)."""

#: Detection runs on every n-th frame by default, the frames between interpolated
#: (``pipeline.detect.DetectorSpec.frame_step``).
#: 2: half of MediaPipe's work. On the pose2sim demo (60 fps) the limb joint centres against Pose2Sim's
#: triangulation move from 45.1 / 86.4 mm (median / p90, every frame) to 46.9 / 88.3, the bones' length
#: steadiness stays within 10 % (forearms 4.9 / 8.4 % from 6.9 / 7.7 %). Step 3 keeps the joints (46.4 / 88.4)
#: but not the right forearm (11.3 %: the arms swing fastest); step 4 passes the limits (50.5 / 98.7);
#: docs/benchmarks.md, whole trial.
DEFAULT_FRAME_STEP = 2
#: The largest frame step accepted (beyond, the interpolated tracks cut corners of any motion).
MAX_FRAME_STEP = 10
