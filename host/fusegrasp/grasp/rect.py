"""Grasp rectangles in the image and GR-ConvNet's rectangle metric (docs/design.md §6).

A rectangle is ``(cx, cy, angle_rad, length_px, width_px)``: centre in pixels (u right, v down), the
angle of the jaws' closing direction from the image's +u axis in (−π/2, π/2] (a parallel-jaw grasp is
the same grasp turned by π), ``length`` along the closing direction (the opening between the pads) and
``width`` across it (the pads' size). A prediction is correct when its IoU with some ground-truth
rectangle exceeds 0.25 and its angle differs from that rectangle's, modulo π, by at most 30°
(Jiang et al. 2011; GR-ConvNet, Kumra et al. 2020).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["wrap_angle", "angle_diff", "rect_corners", "rect_iou", "rect_correct", "as_rect"]


def wrap_angle(a):
    """An angle (or array) wrapped into (−π/2, π/2]: a grasp and its half turn are one grasp."""
    w = np.mod(np.asarray(a, float) + np.pi / 2, np.pi) - np.pi / 2
    w = np.where(w <= -np.pi / 2 + 1e-12, w + np.pi, w)
    return float(w) if np.ndim(w) == 0 else w


def angle_diff(a, b) -> float:
    """|a − b| modulo π, in [0, π/2] (radians): 89° and −89° are 2° apart."""
    d = abs(float(np.mod(float(a) - float(b), np.pi)))
    return min(d, np.pi - d)


def as_rect(r, what: str = "rectangle") -> tuple[float, float, float, float, float]:
    """``r`` as a checked 5-tuple of finite floats with positive length and width."""
    try:
        t = tuple(float(v) for v in r)
    except (TypeError, ValueError):
        raise ValueError(f"{what} {r!r} is not (cx, cy, angle, length, width)") from None
    if len(t) != 5 or not all(math.isfinite(v) for v in t) or t[3] <= 0 or t[4] <= 0:
        raise ValueError(f"{what} {t} must be five finite numbers (cx, cy, angle, length > 0, width > 0)")
    return t


def rect_corners(r) -> np.ndarray:
    """(4, 2) corners (u, v) of a rectangle, in order around it."""
    cx, cy, a, length, width = as_rect(r)
    ax = np.array([math.cos(a), math.sin(a)]) * length / 2
    ac = np.array([-math.sin(a), math.cos(a)]) * width / 2
    c = np.array([cx, cy])
    return np.array([c - ax - ac, c + ax - ac, c + ax + ac, c - ax + ac])


def rect_iou(a, b) -> float:
    """Intersection over union of two rotated rectangles (OpenCV's rotated-rectangle intersection)."""
    import cv2

    ra, rb = as_rect(a), as_rect(b)
    box = lambda r: ((r[0], r[1]), (r[3], r[4]), math.degrees(r[2]))   # noqa: E731
    kind, pts = cv2.rotatedRectangleIntersection(box(ra), box(rb))
    if kind == cv2.INTERSECT_NONE or pts is None or len(pts) < 3:
        inter = 0.0
    else:
        inter = float(cv2.contourArea(cv2.convexHull(pts.astype(np.float32))))
    union = ra[3] * ra[4] + rb[3] * rb[4] - inter
    return inter / union if union > 0 else 0.0


def rect_correct(pred, gts, iou_min: float = 0.25, angle_max_deg: float = 30.0) -> bool:
    """GR-ConvNet's metric: ``pred`` overlaps some rectangle of ``gts`` with IoU above ``iou_min`` and its
    angle differs from that rectangle's (mod π) by at most ``angle_max_deg``."""
    return rect_match(pred, gts, iou_min, angle_max_deg) is not None


def rect_match(pred, gts, iou_min: float = 0.25, angle_max_deg: float = 30.0) -> int | None:
    """Index of the first rectangle of ``gts`` that ``pred`` matches by :func:`rect_correct`'s rule, or None."""
    p = as_rect(pred, "predicted rectangle")
    lim = math.radians(angle_max_deg)
    for i, g in enumerate(gts):
        g = as_rect(g, f"ground-truth rectangle {i}")
        if angle_diff(p[2], g[2]) <= lim + 1e-12 and rect_iou(p, g) > iou_min:
            return i
    return None
