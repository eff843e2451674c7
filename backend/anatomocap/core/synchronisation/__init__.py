"""Synchronising cameras that were not started together, from the person's own motion
(docs/synchronisation.md): :func:`synchronise` finds each camera's offset, :func:`resample_to_reference` puts
every camera's 2D tracks on the reference camera's frame times."""

from anatomocap.core.synchronisation.estimate import METHOD, SyncConfig, SyncResult, synchronise
from anatomocap.core.synchronisation.resample import SyncSpan, resample_to_reference
from anatomocap.core.synchronisation.tracks import CameraTrack, camera_timings, camera_tracks, require_synchronous

__all__ = ["METHOD", "CameraTrack", "SyncConfig", "SyncResult", "SyncSpan", "camera_timings", "camera_tracks",
           "require_synchronous", "resample_to_reference", "synchronise"]
