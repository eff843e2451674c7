"""The pipeline on files: each stage a recipe that the command line and the service's stages both call, on
arrays in memory (``run``) or on files (``*_files``). No web, database, queue or settings imports
(import-linter's contract in pyproject.toml).

- ``detect``: videos → 2D detections (MediaPipe Pose or a lab's Keypoint R-CNN), OpenPose JSON, simulation;
- ``triangulate``: detections + calibration → 3D virtual markers, exposure-timed, coverage-flagged;
- ``augment``: wild keypoints → anatomical markers (OpenCap's augmenter or a lab's own);
- ``joint_centres``: markers → the 12 joint centres;
- ``kinematics``: markers → OpenSim scaling, IK and the gait report;
- ``evaluate``: estimated against marker-based markers, and the camera-subset study;
- ``simulate``: SIMULATED benchmark scenes;
- ``training``, ``augmenter_training``: datasets and the lab's own models.
"""
