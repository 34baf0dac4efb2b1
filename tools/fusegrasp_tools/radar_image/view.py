"""Radar image → the camera's view of the table plane (160 × 120 for the radar encoder, paper §IV).

Each camera pixel's ray meets the table plane at a world point given by the homography of the known
camera pose (:func:`fusegrasp_tools.rgbd.table_homography`); the table-plane radar image (world x, y
grid) is sampled there bilinearly. ``valid`` is False where that point lies outside the radar image's
field (the RMA's zero-padded 512 × 512 grid, ≈ 62 cm around the aperture centre).
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import map_coordinates

from ..rgbd.camera import CameraPose, Intrinsics, table_homography

__all__ = ["RADAR_VIEW_SIZE", "to_camera_view", "radar_png", "RADAR_DB_RANGE"]

RADAR_VIEW_SIZE = (160, 120)
#: dB span of the 16-bit radar PNG below its fixed full scale
RADAR_DB_RANGE = 60.0


def to_camera_view(image: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, intr: Intrinsics, pose: CameraPose,
                   z_plane_m: float = 0.0):
    """Resample a complex table-plane image (ny, nx) on ``x_m`` × ``y_m`` into the view of ``intr``
    (an image focused ``z_plane_m`` above the table: through that plane's homography).

    Returns
    -------
    view : (H, W) complex64; valid : (H, W) bool.
    """
    Hm = table_homography(intr, pose, z_plane_m)
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(float)
    w = np.stack([u, v, np.ones_like(u)], -1) @ Hm.T
    X, Y = w[..., 0] / w[..., 2], w[..., 1] / w[..., 2]
    fx = (X - x_m[0]) / (x_m[1] - x_m[0])
    fy = (Y - y_m[0]) / (y_m[1] - y_m[0])
    valid = (fx >= 0) & (fx <= len(x_m) - 1) & (fy >= 0) & (fy <= len(y_m) - 1) & (w[..., 2] != 0)
    re = map_coordinates(image.real, [fy, fx], order=1, mode="constant")
    im = map_coordinates(image.imag, [fy, fx], order=1, mode="constant")
    out = (re + 1j * im).astype(np.complex64)
    out[~valid] = 0
    return out, valid


def radar_png(view: np.ndarray, full_scale: float) -> np.ndarray:
    """16-bit PNG data: 20·log10(|view| / full_scale) mapped from −RADAR_DB_RANGE…0 dB to 0…65535 (a
    fixed full scale keeps absolute echo strength, which carries material)."""
    db = 20 * np.log10(np.maximum(np.abs(view), 1e-30) / full_scale)
    return np.round(np.clip(1 + db / RADAR_DB_RANGE, 0, 1) * 65535).astype(np.uint16)
