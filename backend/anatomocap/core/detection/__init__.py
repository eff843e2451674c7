"""2D keypoint detection: the detector interface, its backends, and target-subject selection (ALGORITHMS.md §7)."""
