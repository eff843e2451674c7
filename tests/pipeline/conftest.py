"""The pipeline tests reuse the real four-camera trial (pose2sim demo) of the detection tests."""

from tests.core.detection.conftest import demo, demo_calibration, demo_videos  # noqa: F401  (fixtures)
