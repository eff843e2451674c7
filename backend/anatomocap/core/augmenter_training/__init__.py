"""A lab's own marker augmenter: wild keypoints → the lab's anatomical markers, learnt on the CPU from its
marker-based recordings (issue 19).

- :mod:`.config`: the frozen parameters (data augmentations, the network, the training run) and presets;
- :mod:`.features`: the pelvis heading frame, input features and targets, resampling, gap filling;
- :mod:`.augmentations`: rotation about the vertical, scale, mirror with label swap, the detector and
  triangulation errors on the keypoints (noise, bias, dropouts, left/right swaps, outliers);
- :mod:`.model`: the small sequence networks (bidirectional GRU, temporal convolution);
- :mod:`.train`: the training loop (held-out recordings, early stopping, loss log) and inference.
"""
