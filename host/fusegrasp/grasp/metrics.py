"""The two grasp metrics: GR-ConvNet's rectangle metric and a 3-D one it cannot see.

* rectangle: the prediction's IoU with some label above 0.25 and its angle within 30° of that label's
  (mod π) (:func:`fusegrasp.grasp.rect_correct`);
* 3-D: the rectangle is correct **and** the surface the host would grasp at — the heights under both
  pads that :func:`fusegrasp.grasp.pad_heights` reads from the depth the network was given — lies within
  1 cm of the true surface under both pads (the matched label's contact height, from the scene's
  geometry). A wrong depth, the typical failure on transparent objects, fails it even where the
  rectangle is right.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from .pose import pad_heights
from .rect import as_rect, rect_iou, angle_diff

__all__ = ["grasp_3d_correct", "object_grasps", "HEIGHT_TOL_M"]

HEIGHT_TOL_M = 0.01


def grasp_3d_correct(pred, gts, gt_heights_m, heights, *, iou_min: float = 0.25, angle_max_deg: float = 30.0,
                     tol_m: float = HEIGHT_TOL_M) -> tuple[bool, bool]:
    """(rectangle correct, 3-D correct) of ``pred`` against the labels ``gts`` whose true contact heights
    (base z, m) are ``gt_heights_m``; ``heights``: :func:`fusegrasp.grasp.height_map` of the depth the
    grasp was planned on. The 3-D test passes when some label the rectangle matches has its height
    within ``tol_m`` of both pads' surfaces."""
    p = as_rect(pred, "predicted rectangle")
    if len(gt_heights_m) != len(gts):
        raise ValueError(f"{len(gts)} labels but {len(gt_heights_m)} label heights")
    lim = math.radians(angle_max_deg)
    matched = [i for i, g in enumerate(gts)
               if angle_diff(p[2], as_rect(g)[2]) <= lim + 1e-12 and rect_iou(p, g) > iou_min]
    if not matched:
        return False, False
    h1, h2 = pad_heights(p, heights)
    ok = [i for i in matched if abs(h1 - gt_heights_m[i]) <= tol_m and abs(h2 - gt_heights_m[i]) <= tol_m]
    return True, bool(ok)


def object_grasps(candidates, instance: np.ndarray, index: int, *, dilate_px: int = 2) -> list:
    """The candidates (best first) whose centre lies on object ``index`` of the instance map (−1 = table),
    its mask grown by ``dilate_px`` (a rim pinch's centre sits on a wall a pixel wide)."""
    m = np.asarray(instance) == index
    if dilate_px > 0:
        m = ndimage.binary_dilation(m, iterations=dilate_px)
    H, W = m.shape
    out = []
    for c in candidates:
        u, v = int(round(c.rect[0])), int(round(c.rect[1]))
        if 0 <= u < W and 0 <= v < H and m[v, u]:
            out.append(c)
    return out
