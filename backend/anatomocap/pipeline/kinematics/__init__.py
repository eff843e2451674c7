"""Joint kinematics with OpenSim 4.6's own tools: ScaleTool with its MarkerPlacer, InverseKinematicsTool.

OpenSim works through files (models, setups, marker files, motions), so this package sits beside
``pipeline.py`` rather than in ``core`` (which does no file I/O): it writes its inputs and reads OpenSim's
outputs in a scratch folder through ``anatomocap.io``. The pure parts (subject data, the standing pose, angle
tables and their comparison, gait events) are ``anatomocap.core.kinematics`` and ``anatomocap.core.gait``.
``opensim`` is imported inside the functions that use it.
"""
