"""Pinhole camera of the wrist-mounted D435i at the capture pose, and the table-plane homography.

Conventions: camera frame x right, y down, z forward (OpenCV / librealsense); pixel (u, v) is
column, row with pixel centres at integers; ``K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``.
World frame: table centre, table top z = 0, z up (docs/design.md §3). ``R_wc`` maps camera-frame
vectors to world vectors; ``position_m`` is the camera centre in the world.

Intrinsics (docs/references.md): colour at 640 × 480 fx ≈ 612, fy ≈ 611, cx ≈ 314, cy ≈ 238
(librealsense issue 7300); depth at 640 × 480 fx = fy ≈ 385 (librealsense issue 3986). Like TransCG,
depth is aligned to the colour camera, so one set of intrinsics (the colour one) describes every image
of a view.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusegrasp.infer.radar_view import plane_homography
from fusegrasp.links.camera.intrinsics import Intrinsics

__all__ = ["Intrinsics", "CameraPose", "D435_COLOR_640", "D435_DEPTH_FX_640", "D435_BASELINE_M",
           "capture_pose", "pixel_rays", "table_homography", "project"]


#: D435(i) colour camera at 640 × 480 (docs/references.md)
D435_COLOR_640 = Intrinsics(612.0, 611.0, 314.0, 238.0, 640, 480)
#: D435 depth focal length at 640 × 480 (docs/references.md) — used for the stereo noise and occlusion model
D435_DEPTH_FX_640 = 385.0
#: stereo baseline (docs/references.md, 50 mm)
D435_BASELINE_M = 0.050


@dataclass(frozen=True)
class CameraPose:
    """Camera orientation ``R_wc`` (camera → world) and centre ``position_m`` (world)."""
    R_wc: np.ndarray
    position_m: np.ndarray

    def to_dict(self) -> dict:
        return {"R_wc": np.asarray(self.R_wc).tolist(), "position_m": np.asarray(self.position_m).tolist()}


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def capture_pose(height_m: float = 0.60, *, rng: np.random.Generator | None = None,
                 xy_jitter_m: float = 0.0, tilt_jitter_rad: float = 0.0, xy_m=(0.0, 0.0)) -> CameraPose:
    """The capture pose: camera ``height_m`` above the table centre looking straight down, image x
    along world +x and image y along world −y; optional random jitter of position and tilt (a view
    set taken from slightly different wrist poses)."""
    base = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])     # columns: camera axes in the world
    pos = np.array([xy_m[0], xy_m[1], height_m], float)
    if rng is not None and (xy_jitter_m > 0 or tilt_jitter_rad > 0):
        pos[:2] += rng.uniform(-xy_jitter_m, xy_jitter_m, 2)
        base = _rot(0, rng.uniform(-tilt_jitter_rad, tilt_jitter_rad)) @ _rot(1, rng.uniform(-tilt_jitter_rad,
                                                                                            tilt_jitter_rad)) @ base
        base = _rot(2, rng.uniform(-np.pi, np.pi) * 0.0) @ base
    return CameraPose(base, pos)


def pixel_rays(intr: Intrinsics, pose: CameraPose, rows=None, cols=None):
    """World-frame rays through pixel centres.

    Returns
    -------
    origin : (3,) camera centre; directions : (H, W, 3) unit vectors (or (N, 3) for given rows/cols);
    z_axis : (3,) the camera's optical axis in the world (depth = (p − origin) · z_axis).
    """
    if rows is None:
        v, u = np.mgrid[0:intr.height, 0:intr.width].astype(float)
    else:
        v, u = np.asarray(rows, float), np.asarray(cols, float)
    dc = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], -1)
    d = dc @ np.asarray(pose.R_wc).T
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return np.asarray(pose.position_m, float), d, np.asarray(pose.R_wc)[:, 2]


def project(points_w: np.ndarray, intr: Intrinsics, pose: CameraPose):
    """World points (..., 3) → pixel (u, v) (..., 2) and depth z (...,)."""
    pc = (np.asarray(points_w, float) - pose.position_m) @ np.asarray(pose.R_wc)
    z = pc[..., 2]
    return np.stack([intr.fx * pc[..., 0] / z + intr.cx, intr.fy * pc[..., 1] / z + intr.cy], -1), z


def table_homography(intr: Intrinsics, pose: CameraPose, z_plane_m: float = 0.0) -> np.ndarray:
    """3 × 3 homography H with (x, y, 1)ᵀ ∝ H (u, v, 1)ᵀ: pixel → world point on the plane
    z = ``z_plane_m`` (the table). Built from the known camera pose (no image matching)."""
    return plane_homography(intr.matrix, pose.R_wc, pose.position_m, z_plane_m)
