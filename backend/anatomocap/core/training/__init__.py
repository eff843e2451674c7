"""Training the 67-keypoint Keypoint R-CNN (paper §III-C, ALGORITHMS.md §7).

- :mod:`.config`: :class:`~.config.TrainingConfig` with the presets ``paper`` (the paper's schedule) and
  ``small`` (a few hundred iterations on small images, for tests and CPU checks);
- :mod:`.schedule`: learning rate per iteration, the head-only phase, model settings from a config;
- :mod:`.loop`: the resumable training loop over mixed lab/wild batches, with loss records.

File handling (datasets on disk, checkpoint files, loss logs) is the caller's: see
:mod:`anatomocap.pipeline.training`.
"""
