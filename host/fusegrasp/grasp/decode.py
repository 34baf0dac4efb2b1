"""The grasp network's four maps → ranked grasp rectangles (GR-ConvNet's post-processing, with the jaw
size from the gripper's pad size instead of a fraction of the length).

The maps are the quality q ∈ [0, 1], cos 2θ, sin 2θ and the opening in units of the model's
``width_scale_px`` (the same constant the training targets were divided by, read from the manifest, so
a decoded length is the length the network was taught). Like GR-ConvNet the maps are smoothed with a
Gaussian first (σ 2 px on q; σ 1 px on cos 2θ, sin 2θ and the width, each weighted by q: the angle from
the smoothed cos/sin stays right across the ±90° wrap) and the grasps are the local maxima of q.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .gripper import GRIPPER
from .rect import wrap_angle

__all__ = ["decode_maps", "pad_width_px", "GraspCandidate", "QUALITY_THRESHOLD"]


class GraspCandidate(tuple):
    """``(rect, quality)``: a rectangle (cx, cy, angle, length, width) in pixels and its quality."""

    __slots__ = ()

    def __new__(cls, rect, quality):
        return super().__new__(cls, (tuple(float(v) for v in rect), float(quality)))

    @property
    def rect(self):
        return self[0]

    @property
    def quality(self) -> float:
        return self[1]


#: the smoothed quality a grasp must exceed: the one the evaluation scores with (docs/grasp.md), so the robot
#: decodes as the numbers of record were measured
QUALITY_THRESHOLD = 0.1


def _check_map(a, name, shape=None) -> np.ndarray:
    a = np.asarray(a, np.float32)
    if a.ndim != 2:
        raise ValueError(f"grasp map {name}: expected a 2-D (H, W) map, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise ValueError(f"grasp map {name}: shape {a.shape} differs from the quality map's {shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"grasp map {name}: not finite")
    return a


def _check_depth_map(d, shape) -> np.ndarray:
    d = np.asarray(d, np.float32)
    if d.shape != shape:
        raise ValueError(f"depth map: shape {d.shape} differs from the grasp maps' {shape}")
    return d


def pad_width_px(depth_m: np.ndarray, K, cx: float, cy: float, radius_px: float,
                 pad_width_m: float = GRIPPER.pad_width_m) -> float:
    """The pad's size in pixels at the grasp: ``pad_width_m`` · fx / z with z the nearest surface
    (10th percentile of the valid depth) within ``radius_px`` of the centre."""
    H, W = depth_m.shape
    r = int(max(2, round(radius_px)))
    u0, u1 = max(0, int(cx) - r), min(W, int(cx) + r + 1)
    v0, v1 = max(0, int(cy) - r), min(H, int(cy) + r + 1)
    win = depth_m[v0:v1, u0:u1]
    win = win[np.isfinite(win) & (win > 0)]
    if win.size == 0:
        raise ValueError(f"grasp at ({cx:.0f}, {cy:.0f}) px: no valid depth around it to size the pads")
    fx = float(np.asarray(K, float)[0, 0])
    return pad_width_m * fx / float(np.percentile(win, 10))


def decode_maps(q, cos2t, sin2t, width, *, width_scale_px: float, depth_m, K, k: int = 10,
                min_distance_px: int = 4, threshold: float = QUALITY_THRESHOLD, pad_width_m: float = GRIPPER.pad_width_m,
                smooth: bool = True) -> list[GraspCandidate]:
    """Up to ``k`` grasps, best first, from one image's maps (each (H, W)).

    ``length`` = width map × ``width_scale_px``; ``width`` (the jaw size) = the pad's size in pixels at the
    grasp's depth (from ``depth_m`` and the intrinsics ``K``) — never a fraction of the length."""
    q = _check_map(q, "quality")
    c, s, w = (_check_map(a, n, q.shape) for a, n in ((cos2t, "cos2θ"), (sin2t, "sin2θ"), (width, "width")))
    if not (np.isfinite(width_scale_px) and width_scale_px > 0):
        raise ValueError(f"width_scale_px must be a finite number > 0, not {width_scale_px}")
    depth_m = _check_depth_map(depth_m, q.shape)
    if smooth:
        # the angle and opening averaged with the quality as weight (a normalised convolution): a thin
        # region of high quality (a rim pinch's) keeps its own opening instead of one diluted by the
        # zeros the network puts around it
        wq = np.clip(q, 0, None)
        norm = ndimage.gaussian_filter(wq, 1.0) + 1e-6
        c, s, w = (ndimage.gaussian_filter(a * wq, 1.0) / norm for a in (c, s, w))
        q = ndimage.gaussian_filter(q, 2.0)
    peaks = (q == ndimage.maximum_filter(q, size=2 * min_distance_px + 1, mode="constant", cval=-np.inf)) & (q > threshold)
    vs, us = np.nonzero(peaks)
    order = np.argsort(-q[vs, us], kind="stable")
    out = []
    for i in order:
        if len(out) == k:
            break
        v, u = int(vs[i]), int(us[i])
        ang = wrap_angle(0.5 * np.arctan2(s[v, u], c[v, u]))
        length = max(float(w[v, u]) * width_scale_px, 1.0)
        try:
            jaw = pad_width_px(depth_m, K, u, v, length / 2, pad_width_m)
        except ValueError:
            continue        # over a hole of the depth (a raw sensor's): no surface to size the pads on, no grasp
        out.append(GraspCandidate((float(u), float(v), ang, length, jaw), float(q[v, u])))
    return out
