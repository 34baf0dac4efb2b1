"""Depth reprojected into the colour camera's pixels (``rs.align``'s job)."""
from __future__ import annotations

import numpy as np

__all__ = ["align_depth"]


def align_depth(depth: np.ndarray, intr: dict, color_hw: tuple[int, int], K_color=None) -> np.ndarray:
    """Z16 depth image → the colour camera's (H, W) grid; nearest depth wins where pixels collide.

    Each depth pixel fills the colour pixels its footprint covers (its centre projected, ± half its size
    scaled by the focal-length and depth ratio, as ``rs.align`` projects a pixel's corners), so a colour
    grid finer than the depth one (the D435's colour camera at its own resolution) has no holes between
    the landings. ``K_color``: the 3 × 3 intrinsics of the (H, W) grid to project into (e.g. the colour
    camera cropped and scaled to the networks' 320 × 240) instead of ``intr["color"]``.
    ``depth_to_color.rotation`` is row-major (pyrealsense2's ``extrinsics.rotation`` is column-major:
    transpose it when writing the file)."""
    di = intr["depth"]
    if K_color is None:
        ci = intr.get("color", intr["depth"])
        K_color = np.array([[ci.fx, 0, ci.ppx], [0, ci.fy, ci.ppy], [0, 0, 1.0]])
    K_color = np.asarray(K_color, float)
    scale = intr.get("depth_scale", 0.001)
    R = np.asarray(intr["depth_to_color"]["rotation"], float).reshape(3, 3)
    T = np.asarray(intr["depth_to_color"]["translation"], float)
    v, u = np.nonzero(depth)
    z = depth[v, u].astype(float) * scale
    pts = np.stack([(u - di.ppx) / di.fx * z, (v - di.ppy) / di.fy * z, z], axis=1) @ R.T + T
    ok = pts[:, 2] > 0
    pts, z, zc = pts[ok], z[ok], pts[ok, 2]
    uf = pts[:, 0] / zc * K_color[0, 0] + K_color[0, 2]
    vf = pts[:, 1] / zc * K_color[1, 1] + K_color[1, 2]
    # the colour pixels (integer centres) inside the footprint [c − h, c + h); a footprint under one
    # pixel fills the pixel its centre is in
    def span(c, h):
        lo, hi = np.ceil(c - h).astype(int), np.ceil(c + h).astype(int) - 1
        small = (hi < lo) | (2 * h < 1)
        r = np.round(c).astype(int)
        return np.where(small, r, lo), np.where(small, r, hi)

    u_lo, u_hi = span(uf, 0.5 * K_color[0, 0] / di.fx * z / zc)
    v_lo, v_hi = span(vf, 0.5 * K_color[1, 1] / di.fy * z / zc)
    H, W = color_hw
    out = np.full((H, W), np.iinfo(np.uint16).max, np.uint16)
    zz = np.clip(np.round(zc / scale), 1, 65534).astype(np.uint16)
    span_u, span_v = (int((u_hi - u_lo).max()) + 1, int((v_hi - v_lo).max()) + 1) if zz.size else (0, 0)
    for dv in range(span_v):
        for du in range(span_u):
            uc, vc = u_lo + du, v_lo + dv
            m = (uc <= u_hi) & (vc <= v_hi) & (uc >= 0) & (uc < W) & (vc >= 0) & (vc < H)
            np.minimum.at(out, (vc[m], uc[m]), zz[m])
    out[out == np.iinfo(np.uint16).max] = 0
    return out
