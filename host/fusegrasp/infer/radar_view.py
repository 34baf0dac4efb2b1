"""The depth network's radar inputs from a radar z-stack, in the camera's view (docs/design.md §3).

The RMA images the table and the focus planes above it on the aperture's world grid (x, y, table at
z = 0). The network sees them as the camera does: each camera pixel's ray meets the plane z = h at a
world point given by the plane's homography from the known camera pose, and the plane's image is
sampled there bilinearly (``valid`` is False where that point lies outside the radar's grid). From the
planes in the camera view comes the top-height map (:func:`~fusegrasp.radar.imaging.top_height_map`),
and from all of them the normalised inputs of :mod:`.preprocess`.

The dataset generator makes its radar views with these same functions
(``fusegrasp_sim.radar_image.view`` / ``zstack`` call them), so what the host feeds the network from
a live scan is what the network was trained on.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import map_coordinates

from ..links.camera.intrinsics import scale_intrinsics
from ..radar.imaging import top_height_map
from .preprocess import (RADAR_PLANES_M, RADAR_SIZE, radar_db_from_complex, radar_height_input, radar_planes_input,
                         radar_top_depth)

__all__ = ["TOP_FLOOR_DB", "plane_homography", "to_camera_view", "camera_plane_stack",
           "camera_top_map", "radar_inputs"]

#: a top must lie within this many dB of the radar's full scale to count: the span of the magnitude
#: input (``RADAR_DB_RANGE``). Why not a few noise std: the table's own texture and the sidelobes of
#: its strong returns stand far above the noise (a 4-σ floor gave tops on 37 % of the test views'
#: non-transparent pixels; −60 dB, after smoothing, 10 %, with 65 % of the transparent ones kept:
#: ``studies/radar_height_channel.py stats``), and a floor tied to the full scale means the same on the rig
TOP_FLOOR_DB = -60.0


def plane_homography(K, R_wc, position_m, z_plane_m: float = 0.0) -> np.ndarray:
    """3 × 3 homography H with (x, y, 1)ᵀ ∝ H (u, v, 1)ᵀ: pixel → world point on the plane z = ``z_plane_m``.

    Parameters
    ----------
    K : (3, 3) camera intrinsics of the image the pixels belong to
    R_wc : (3, 3) camera → world rotation (its columns are the camera's axes in the world)
    position_m : (3,) camera centre in the world (the radar image's frame, table at z = 0)
    """
    R_cw = np.asarray(R_wc, float).T
    t = -R_cw @ (np.asarray(position_m, float) - np.array([0.0, 0.0, z_plane_m]))
    return np.linalg.inv(np.asarray(K, float) @ np.column_stack([R_cw[:, 0], R_cw[:, 1], t]))


def to_camera_view(image, x_m, y_m, K, size, R_wc, position_m, z_plane_m: float = 0.0):
    """Resample a complex image (ny, nx) on the world grid ``x_m`` × ``y_m``, focused ``z_plane_m``
    above the table, into the ``size`` = (width, height) view of intrinsics ``K``.

    Returns
    -------
    view : (height, width) complex64; valid : (height, width) bool.
    """
    image = np.asarray(image)
    x_m, y_m = np.asarray(x_m, float), np.asarray(y_m, float)
    if image.shape != (len(y_m), len(x_m)):
        raise ValueError(f"radar image {image.shape} does not match its grid ({len(y_m)}, {len(x_m)})")
    Hm = plane_homography(K, R_wc, position_m, z_plane_m)
    v, u = np.mgrid[0:int(size[1]), 0:int(size[0])].astype(float)
    w = np.stack([u, v, np.ones_like(u)], -1) @ Hm.T
    with np.errstate(divide="ignore", invalid="ignore"):
        X, Y = w[..., 0] / w[..., 2], w[..., 1] / w[..., 2]
    fx = (X - x_m[0]) / (x_m[1] - x_m[0])
    fy = (Y - y_m[0]) / (y_m[1] - y_m[0])
    valid = (fx >= 0) & (fx <= len(x_m) - 1) & (fy >= 0) & (fy <= len(y_m) - 1) & (w[..., 2] != 0)
    fx, fy = np.where(valid, fx, 0.0), np.where(valid, fy, 0.0)
    re = map_coordinates(image.real, [fy, fx], order=1, mode="constant")
    im = map_coordinates(image.imag, [fy, fx], order=1, mode="constant")
    out = (re + 1j * im).astype(np.complex64)
    out[~valid] = 0
    return out, valid


def camera_plane_stack(planes, heights_m, x_m, y_m, K, size, R_wc, position_m) -> tuple[np.ndarray, np.ndarray]:
    """Focus planes (P, ny, nx) at ``heights_m`` above the table (ascending, > 0) in the camera view:
    (P, height, width) float32 magnitudes (0 where a plane does not cover the pixel) and the heights,
    each plane resampled through its own plane's homography (a top h up lands where the camera sees it)."""
    hs = np.asarray(heights_m, float)
    if hs.ndim != 1 or hs.size == 0 or hs[0] <= 0 or np.any(np.diff(hs) <= 0):
        raise ValueError(f"plane heights must be > 0 and ascend from the table: {hs.tolist()}")
    if len(planes) != hs.size:
        raise ValueError(f"{len(planes)} focus planes for {hs.size} heights")
    views = []
    for img, z in zip(planes, hs):
        v, valid = to_camera_view(img, x_m, y_m, K, size, R_wc, position_m, z_plane_m=z)
        views.append(np.where(valid, np.abs(v), 0.0).astype(np.float32))
    return np.stack(views), hs.astype(np.float32)


def camera_top_map(table_view, plane_mags, heights_m, *, full_scale: float, floor_db: float = TOP_FLOOR_DB) -> np.ndarray:
    """Top height above the table (m, NaN = none) per camera pixel, from the table-plane image and the
    planes already in the camera view; tops weaker than ``floor_db`` below ``full_scale`` do not count."""
    floor = float(full_scale) * 10 ** (floor_db / 20)
    stack = np.concatenate([np.abs(np.asarray(table_view))[None], np.asarray(plane_mags)])
    return top_height_map(stack, np.concatenate([[0.0], np.asarray(heights_m, float)]),
                          min_magnitude=floor).astype(np.float32)


def radar_inputs(image, *, K, image_size, R_wc, position_m, full_scale: float) -> dict:
    """The keyword arguments ``radar01``, ``radar_valid``, ``radar_height_m``, ``radar_planes01``,
    ``radar_top_depth_m`` of :func:`~fusegrasp.infer.prepare_inputs` from a z-stack radar image.

    Parameters
    ----------
    image : :class:`~fusegrasp.radar.imaging.RadarImage` imaged with
        ``heights_m = (0,) + RADAR_PLANES_M`` (``image_session(..., heights_m=...)``): its ``stack``
        holds the table plane first, then the focus planes
    K, image_size : the camera's 3 × 3 intrinsics and the (width, height) of the image they describe
        (the RGB-D frame); scaled here to the radar inputs' 160 × 120
    R_wc, position_m : the camera's pose in the radar image's world frame (table at z = 0); on a rig
        :func:`~fusegrasp.infer.camera_pose` of the tool pose at the capture and ``cfg.camera``
    full_scale : linear magnitude that maps to 0 dB (the datasets' ``labels1.json`` ``radar.full_scale``;
        a 0.01 m² reflector on the table at the aperture centre reads −6 dB). On a rig: the calibration's
        ``full_scale`` (``fusegrasp calibrate --reflector-rcs``; :func:`fusegrasp.radar.full_scale.full_scale_for`
        checks it was measured with the scan's configuration)
    """
    if full_scale is None:
        raise ValueError("no radar full scale: measure it with `fusegrasp calibrate --reflector-rcs M2` (the "
                         "calibration file's full_scale, fusegrasp.radar.full_scale.full_scale_for)")
    if not (np.isfinite(full_scale) and full_scale > 0):
        raise ValueError(f"radar full scale must be a finite number > 0, got {full_scale}")
    stack = getattr(image, "stack", None)
    hs = (getattr(image, "info", None) or {}).get("heights_m")
    want = (0.0,) + tuple(RADAR_PLANES_M)
    if stack is None or hs is None:
        raise ValueError(f"the radar image has no z-stack: image it with heights_m={list(want)}")
    if len(hs) != len(want) or not np.allclose(hs, want, atol=1e-4):
        raise ValueError(f"the radar image's z-stack is at {list(hs)} m; the networks take {list(want)} m")
    Kr = scale_intrinsics(K, image_size, RADAR_SIZE)
    table, valid = to_camera_view(stack[0], image.x_m, image.y_m, Kr, RADAR_SIZE, R_wc, position_m)
    mags, heights = camera_plane_stack(stack[1:], want[1:], image.x_m, image.y_m, Kr, RADAR_SIZE, R_wc, position_m)
    top = radar_height_input(camera_top_map(table, mags, heights, full_scale=full_scale), valid)
    return {"radar01": radar_db_from_complex(table, full_scale, valid), "radar_valid": valid,
            "radar_height_m": top, "radar_planes01": radar_planes_input(mags, heights, full_scale, valid),
            "radar_top_depth_m": radar_top_depth(top, Kr, R_wc, position_m)}
