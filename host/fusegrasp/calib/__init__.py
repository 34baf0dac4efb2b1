"""Rig calibration: the camera's mount on the flange (hand-eye), the radar's mount, the gripper.

* :mod:`.target` — the printed checkerboard (geometry, the printable PNG);
* :mod:`.handeye` — view planning checked against the workspace, corner detection, OpenCV's
  ``calibrateHandEye`` (several methods) and a reprojection refinement, residuals, degenerate pose sets;
* :mod:`.radar_mount` — the radar's antenna reference on the flange from the reflector scan;
* :mod:`.gripper` — the width offset and force scale of the gripper;
* :mod:`.cli` — the ``calibrate-hand-eye``, ``calibrate-radar-mount`` and ``calibrate-gripper`` commands.

docs/rig-calibration.md describes the methods and the measured accuracy.
"""
