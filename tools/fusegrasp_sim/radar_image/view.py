"""Radar image → the camera's view of the table plane (160 × 120 for the radar encoder, paper §IV).

Each camera pixel's ray meets the table plane at a world point given by the homography of the known
camera pose (:func:`fusegrasp_sim.rgbd.table_homography`); the table-plane radar image (world x, y
grid) is sampled there bilinearly. ``valid`` is False where that point lies outside the radar image's
field (the RMA's zero-padded 512 × 512 grid, ≈ 62 cm around the aperture centre). One implementation
with the host's (``fusegrasp.infer.radar_view``), so the dataset's radar views are what the host makes
from a live scan.
"""
from __future__ import annotations

import numpy as np

from fusegrasp.infer.radar_view import to_camera_view as host_view

from ..rgbd.camera import CameraPose, Intrinsics

__all__ = ["RADAR_VIEW_SIZE", "to_camera_view", "radar_png", "RADAR_DB_RANGE"]

RADAR_VIEW_SIZE = (160, 120)
#: dB span of the 16-bit radar PNG below its fixed full scale
RADAR_DB_RANGE = 60.0


def to_camera_view(image: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, intr: Intrinsics, pose: CameraPose,
                   z_plane_m: float = 0.0):
    """Resample a complex table-plane image (ny, nx) on ``x_m`` × ``y_m`` into the view of ``intr``
    (an image focused ``z_plane_m`` above the table: through that plane's homography). The host's
    :func:`fusegrasp.infer.radar_view.to_camera_view`, which feeds the network from a live scan.

    Returns
    -------
    view : (H, W) complex64; valid : (H, W) bool.
    """
    return host_view(image, x_m, y_m, intr.matrix, (intr.width, intr.height), pose.R_wc, pose.position_m, z_plane_m)


def radar_png(view: np.ndarray, full_scale: float) -> np.ndarray:
    """16-bit PNG data: 20·log10(|view| / full_scale) mapped from −RADAR_DB_RANGE…0 dB to 0…65535 (a
    fixed full scale keeps absolute echo strength, which carries material)."""
    db = 20 * np.log10(np.maximum(np.abs(view), 1e-30) / full_scale)
    return np.round(np.clip(1 + db / RADAR_DB_RANGE, 0, 1) * 65535).astype(np.uint16)
