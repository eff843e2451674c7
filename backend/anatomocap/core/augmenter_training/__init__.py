"""A lab's own marker augmenter: OpenCap's augmenter plus the lab's placement of each marker, learnt on the
CPU from its marker-based recordings (issues 19 and 29).

- :mod:`.config`: the frozen parameters (the keypoint errors of the noisy copies, the bound and the pull
  toward zero, the run) and presets;
- :mod:`.segment_frames`: the segments' own frames from wild keypoints, and which segment carries each marker;
- :mod:`.residual`: the correction and the augmenter that applies it on top of its base;
- :mod:`.augmentations`: the detector and triangulation errors on the keypoints (noise, bias, dropouts,
  left/right swaps, outliers);
- :mod:`.train`: learning the correction (held-out recordings, loss log);
- :mod:`.data`: training recordings from marker-based trials (keypoints synthesised from the markers).
"""
