"""The camera's pose in the radar image's world frame, from the arm's tool pose and the camera mount.

The radar image lives in the world frame the arm reports (table at z = 0); the networks need the
camera's pose in that frame to resample the radar into the camera's view
(:func:`~fusegrasp.infer.radar_inputs`'s ``R_wc``, ``position_m``). The camera rides on the wrist, so
its pose at a capture is the tool pose at the capture's time composed with the fixed mount
(``[camera]`` in the configuration, a hand-eye calibration's result).
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

from ..config.schema import CameraMountConfig


def mount_rotation(mount: CameraMountConfig) -> np.ndarray:
    """3 × 3 rotation camera → tool of the mount (columns: the camera axes in the tool frame)."""
    return Rotation.from_euler("xyz", mount.rpy_deg, degrees=True).as_matrix()


def camera_pose(tool_xyz_m, tool_quat_wxyz, mount: CameraMountConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(R_wc, position_m)`` of the camera for a tool pose (position, unit quaternion w x y z, as the arm's
    pose stream and :meth:`~fusegrasp.sync.streams.PoseTrack.at` give them)."""
    p = np.asarray(tool_xyz_m, float).ravel()
    q = np.asarray(tool_quat_wxyz, float).ravel()
    if p.size != 3 or q.size != 4 or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        raise ValueError(f"tool pose: expected 3 finite positions and a finite w x y z quaternion, got {p}, {q}")
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > 1e-3:
        raise ValueError(f"tool pose: the quaternion {q} is not a unit quaternion (norm {n:.4f})")
    if mount == CameraMountConfig():
        warnings.warn("the camera mount is the configuration's placeholder ([camera] not measured): the radar "
                      "is resampled into a camera view that may be centimetres off; fill [camera] from a "
                      "hand-eye calibration", stacklevel=2)
    r_wt = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()
    return r_wt @ mount_rotation(mount), p + r_wt @ np.asarray(mount.position_m, float)
