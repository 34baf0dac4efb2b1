"""From a grasp rectangle in the image to a gripper pose and opening in the arm's base frame.

The camera's pose in the base frame comes from the arm's tool pose at the capture composed with the
camera mount (:func:`fusegrasp.infer.camera_pose`). The grasp height comes from the depth under both pads,
not from the centre pixel (over an open vessel the centre sees the inside bottom): each pad closes onto
the strip of the rectangle it sweeps (from its end to a quarter of the length past the centre, across the
pad's width), and the surface under it is the 98th percentile of the heights the depth gives there. The grasp
is planned at the lower of the two surfaces: the TCP (the pads' centre) half the finger depth below it,
the fingertips never nearer the table than the gripper's clearance. The centre and the closing direction
are where the rays through the rectangle's centre and ends meet that plane, so a tilted camera or an
object off the optical axis gives the right opening in metres.

Tool orientation: at the arm's reference orientation (w, x, y, z) = (1, 0, 0, 0) the gripper points
straight down and closes along the base's x axis; a grasp turns it about the vertical by its yaw,
wrapped into (−90°, 90°] (the jaws are symmetric under a half turn). The tool point of the arm's pose
stream is taken to be the TCP. Every pose (grasp, pre-grasp above it, lift above it) is checked against
``cfg.workspace`` (position, tilt, yaw) and the opening against ``cfg.gripper`` and the hand's stroke
before anything is returned: a grasp that breaks a limit raises :class:`~fusegrasp.links.arm.WorkspaceError`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gripper import GRIPPER, GripperGeometry
from .rect import as_rect, wrap_angle

__all__ = ["Grasp", "height_map", "pad_strips", "pad_heights", "plan_grasp", "PAD_PERCENTILE"]

#: the percentile of the heights in a pad's strip taken as the surface it closes onto: the top of a thin
#: rim that fills a few per cent of the strip, robust to the odd stray pixel
PAD_PERCENTILE = 98.0


@dataclass(frozen=True)
class Grasp:
    """A checked grasp in the base frame (metres; quaternions w, x, y, z)."""
    rect: tuple
    quality: float
    position_m: tuple          # the TCP at the grasp
    quat_wxyz: tuple
    opening_m: float
    pre_grasp_m: tuple
    lift_m: tuple
    pad_heights_m: tuple       # the surface under each pad (base z)
    yaw_deg: float

    def to_json(self) -> dict:
        """The ``fusegrasp grasp --json`` entry (docs/design.md §6) plus the approach and lift."""
        qw, qx, qy, qz = self.quat_wxyz
        return {"rect": [round(v, 4) for v in self.rect], "quality": round(self.quality, 4),
                "pose_base": [round(v, 5) for v in self.position_m] + [round(v, 6) for v in (qx, qy, qz, qw)],
                "opening_m": round(self.opening_m, 5), "pre_grasp_base": [round(v, 5) for v in self.pre_grasp_m],
                "lift_base": [round(v, 5) for v in self.lift_m],
                "pad_heights_m": [round(v, 5) for v in self.pad_heights_m]}


def _camera(K, R_wc, position_m):
    K = np.asarray(K, float)
    R = np.asarray(R_wc, float)
    p = np.asarray(position_m, float).ravel()
    if K.shape != (3, 3) or R.shape != (3, 3) or p.shape != (3,) or not (np.all(np.isfinite(K)) and
                                                                         np.all(np.isfinite(R)) and np.all(np.isfinite(p))):
        raise ValueError(f"camera: expected finite K (3, 3), R_wc (3, 3) and position (3,), got {K.shape}, {R.shape}, {p.shape}")
    if abs(np.linalg.det(R) - 1) > 1e-3 or np.abs(R.T @ R - np.eye(3)).max() > 1e-3:
        raise ValueError("camera: R_wc is not a rotation matrix")
    return K, R, p


def height_map(depth_m, K, R_wc, position_m) -> np.ndarray:
    """Base-frame height z of every pixel's surface point (NaN where the depth is missing)."""
    K, R, p = _camera(K, R_wc, position_m)
    d = np.asarray(depth_m, float)
    H, W = d.shape
    v, u = np.mgrid[0:H, 0:W].astype(float)
    rz = R[2, 0] * (u - K[0, 2]) / K[0, 0] + R[2, 1] * (v - K[1, 2]) / K[1, 1] + R[2, 2]
    z = p[2] + d * rz
    return np.where(np.isfinite(d) & (d > 0), z, np.nan)


def pad_strips(rect, shape) -> tuple[np.ndarray, np.ndarray]:
    """The pixels (rows, cols) each pad sweeps as the jaws close: from its end of the rectangle to a
    quarter of the length past the centre (a rim pinch's wall need not lie at the centre), across the
    pad's width. Returns two (rows, cols) index pairs."""
    cx, cy, a, length, width = as_rect(rect)
    H, W = shape
    r = int(math.ceil(math.hypot(length, width) / 2)) + 1
    u0, u1, v0, v1 = max(0, int(cx) - r), min(W, int(cx) + r + 2), max(0, int(cy) - r), min(H, int(cy) + r + 2)
    v, u = np.mgrid[v0:v1, u0:u1]
    du, dv = u - cx, v - cy
    s = du * math.cos(a) + dv * math.sin(a)            # along the closing direction
    t = -du * math.sin(a) + dv * math.cos(a)           # across it
    across = np.abs(t) <= width / 2
    out = []
    for sign in (-1, 1):
        m = across & (sign * s <= length / 2 + 0.5) & (sign * s >= -length / 4)
        out.append((v[m], u[m]))
    return out[0], out[1]


def pad_heights(rect, heights: np.ndarray, percentile: float = PAD_PERCENTILE) -> tuple[float, float]:
    """The surface height (base z, m) under each pad from a :func:`height_map`; NaN where its strip has
    no valid depth."""
    out = []
    for rows, cols in pad_strips(rect, heights.shape):
        h = heights[rows, cols]
        h = h[np.isfinite(h)]
        out.append(float(np.percentile(h, percentile)) if h.size else math.nan)
    return out[0], out[1]


def _ray_plane(u, v, z_plane, K, R, p) -> np.ndarray:
    d = R @ np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0])
    if abs(d[2]) < 1e-9:
        raise ValueError(f"pixel ({u:.1f}, {v:.1f}): its ray is parallel to the grasp plane")
    t = (z_plane - p[2]) / d[2]
    if t <= 0:
        raise ValueError(f"pixel ({u:.1f}, {v:.1f}): the grasp plane z = {z_plane:.3f} m is behind the camera")
    return p + t * d


def plan_grasp(rect, quality: float, depth_m, K, R_wc, position_m, cfg, *, heights=None,
               gripper: GripperGeometry = GRIPPER, label: str = "grasp") -> Grasp:
    """The checked base-frame grasp of one rectangle (see the module docstring).

    Raises
    ------
    ValueError
        No depth under a pad, or a camera that cannot see the grasp plane.
    fusegrasp.links.arm.WorkspaceError
        A pose outside ``cfg.workspace`` (position, tilt, yaw) or an opening outside ``cfg.gripper`` /
        the hand's stroke.
    """
    from ..links.arm import check_grip, check_target
    from ..links.arm.link import WorkspaceError

    K, R, p = _camera(K, R_wc, position_m)
    cx, cy, a, length, width = as_rect(rect, label)
    if heights is None:
        heights = height_map(depth_m, K, R, p)
    h1, h2 = pad_heights(rect, heights)
    if not (math.isfinite(h1) and math.isfinite(h2)):
        raise ValueError(f"{label} at ({cx:.0f}, {cy:.0f}) px: no valid depth under "
                         f"{'both pads' if not (math.isfinite(h1) or math.isfinite(h2)) else 'one pad'}")
    surface = min(h1, h2)
    tcp_z = max(surface - gripper.tcp_depth_m, gripper.table_clearance_m + gripper.finger_depth_m / 2)
    ends = [_ray_plane(cx + sgn * length / 2 * math.cos(a), cy + sgn * length / 2 * math.sin(a), surface, K, R, p)
            for sgn in (-1, 1)]
    centre = _ray_plane(cx, cy, surface, K, R, p)
    axis = ends[1] - ends[0]
    opening = float(np.hypot(axis[0], axis[1]))
    yaw = wrap_angle(math.atan2(axis[1], axis[0]))
    quat = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    pos = (float(centre[0]), float(centre[1]), float(tcp_z))
    desc = f"{label} at ({cx:.0f}, {cy:.0f}) px"
    if not opening <= gripper.max_opening_m:
        raise WorkspaceError(f"{desc}: opening {opening * 1e3:.1f} mm is beyond the hand's stroke "
                             f"{gripper.max_opening_m * 1e3:.0f} mm")
    check_grip(cfg.gripper, width_m=opening, label=f"{desc}: opening")
    pre = (pos[0], pos[1], pos[2] + gripper.approach_m)
    lift = (pos[0], pos[1], pos[2] + gripper.lift_m)
    for name, xyz in (("grasp pose", pos), ("pre-grasp pose", pre), ("lift pose", lift)):
        check_target(xyz, cfg.workspace, quat_wxyz=quat, label=f"{desc}: {name}")
    return Grasp(tuple(map(float, rect)), float(quality), pos, quat, opening, pre, lift, (h1, h2),
                 math.degrees(yaw))
