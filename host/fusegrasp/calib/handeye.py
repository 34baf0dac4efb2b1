"""Camera hand-eye calibration (eye-in-hand): where the camera sits in the frame of the arm's pose stream.

The arm visits a planned set of poses over the printed checkerboard (:mod:`.target`) lying on the table;
at each the camera takes a frame and the arm reports its pose. Per view:

1. **Detect** the inner corners (``cv2.findChessboardCornersSB``, sub-pixel); a view where the whole
   board is not found is rejected (and said so). The corner order is fixed by the board's colours: the
   detector may return the grid from either end, and the square outside the first corner is black.
2. **Board pose in the camera** ``T_c_b`` from the corners and the intrinsics (``cv2.solvePnP``,
   iterative, from the IPPE planar solution).
3. **Hand-eye**: with the tool poses ``T_w_t`` the mount ``X = T_t_c`` solves ``A X = X B`` over pairs
   of views (``cv2.calibrateHandEye``: Tsai–Lenz, Park–Martin, Horaud, Andreff, Daniilidis, each
   reported). The result is the method whose corners reproject best through the board's mean pose.
4. **Intrinsics** (optional, ``calibrate_intrinsics``): ``cv2.calibrateCamera`` on the same views, from
   the device's intrinsics (focal lengths, principal point, k1 and k2), before step 2. The mount's
   translation along the view scales with the focal length: a device focal length 1 % off puts the mount
   ≈ 4 mm off at 0.4 m (docs/rig-calibration.md).

Residuals, per method: the board's pose seen from each view, ``T_w_t · X · T_c_b``, is one fixed pose
on a right answer; the spread of its centre (mm) and orientation (degrees) over the views, and the
corners' reprojection error (px) through the mean board pose.

A **degenerate pose set** is refused before solving: when the rotations between the views turn about
one axis only, the mount's offset along that axis does not enter ``A X = X B`` (Tsai and Lenz 1989: two
motions with non-parallel rotation axes are needed). The planner tilts the tool about two horizontal
axes and turns it about the vertical, within the workspace's tilt cone and yaw range, and every pose is
checked against the workspace before anything moves.
"""
from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..config.schema import CameraMountConfig, Config
from ..links.arm.link import WorkspaceError, check_target
from .target import DEFAULT_BOARD, Checkerboard

log = logging.getLogger(__name__)

__all__ = ["METHODS", "MIN_VIEWS", "MIN_SECOND_AXIS_DEG", "ViewPlan", "View", "HandEyeResult", "MethodResult",
           "HandEyeError", "plan_views", "check_plan", "board_pose_on_table", "detect_corners", "check_rotations",
           "solve_hand_eye", "capture_views", "save_views", "load_views", "mount_to_config", "VIEWS_FORMAT"]

VIEWS_FORMAT = "fusegrasp.handeye-views/1"
#: OpenCV's closed-form solvers (cv2.CALIB_HAND_EYE_*), all run and reported
METHODS = ("tsai", "park", "horaud", "andreff", "daniilidis")
#: usable views (target found) below which the command refuses: the closed-form solvers need 3 (two
#: motions), the residuals need more; 6 leaves a view to lose from the planner's 15 more than twice over
MIN_VIEWS = 6
#: rotation about the second principal axis of the view set (rms over pairs) needed to fix the mount's
#: offset along the first; the planner's set has ≈ 20°
MIN_SECOND_AXIS_DEG = 5.0


class HandEyeError(ValueError):
    """The views cannot give a mount (too few, the target not found, a degenerate pose set)."""


@dataclass(frozen=True)
class ViewPlan:
    """A tool pose to visit: position (m) and orientation (unit quaternion w, x, y, z, world frame)."""
    xyz_m: tuple
    quat_wxyz: tuple


@dataclass
class View:
    """One captured view: the arm's reported tool pose and the colour frame (or its file)."""
    xyz_m: np.ndarray
    quat_wxyz: np.ndarray
    image: np.ndarray | None = None
    image_file: str | None = None
    corners: np.ndarray | None = None     # (N, 2) detected corners, None when the board was not found


@dataclass
class MethodResult:
    name: str
    R_tc: np.ndarray                    # camera → tool rotation (the mount)
    t_tc_m: np.ndarray                  # camera centre in the tool frame
    spread_mm: float                    # rms distance of the board centres seen from each view to their mean
    spread_deg: float                   # rms angle of the board orientations to their mean
    reprojection_px: float              # rms corner reprojection error through the mean board pose
    per_view_mm: np.ndarray = field(default=None)
    per_view_deg: np.ndarray = field(default=None)
    T_wb: np.ndarray = field(default=None)   # the board's mean pose in the world seen through this mount

    def to_dict(self) -> dict:
        return {"method": self.name, "position_m": self.t_tc_m.tolist(),
                "rpy_deg": Rotation.from_matrix(self.R_tc).as_euler("xyz", degrees=True).tolist(),
                "spread_mm": self.spread_mm, "spread_deg": self.spread_deg, "reprojection_px": self.reprojection_px,
                "per_view_mm": np.asarray(self.per_view_mm).tolist(), "per_view_deg": np.asarray(self.per_view_deg).tolist()}


@dataclass
class HandEyeResult:
    methods: list[MethodResult]          # every closed-form method that gave a finite answer
    best: MethodResult                   # the one written to the configuration (least reprojection error)
    K: np.ndarray                        # intrinsics used (calibrated when asked)
    dist: np.ndarray
    used: list[int]                      # indices of the views used
    rejected: dict[int, str]             # index -> why
    second_axis_deg: float
    intrinsics_rms_px: float | None = None   # cv2.calibrateCamera's reprojection error, when run
    intrinsics_initial: np.ndarray | None = None

    def summary(self, truth: tuple[np.ndarray, np.ndarray] | None = None) -> str:
        lines = [f"views: {len(self.used)} used, {len(self.rejected)} rejected"
                 + "".join(f"\n  view {i} rejected: {why}" for i, why in sorted(self.rejected.items())),
                 f"rotation about the second axis of the view set: {self.second_axis_deg:.1f}° rms"]
        if self.intrinsics_rms_px is not None:
            k0, k = self.intrinsics_initial, self.K
            lines.append(f"intrinsics from the views (cv2.calibrateCamera, {self.intrinsics_rms_px:.3f} px rms): "
                         f"fx {k[0, 0]:.2f} fy {k[1, 1]:.2f} cx {k[0, 2]:.2f} cy {k[1, 2]:.2f} "
                         f"(device: {k0[0, 0]:.2f} {k0[1, 1]:.2f} {k0[0, 2]:.2f} {k0[1, 2]:.2f})")
        head = f"{'method':<11} {'x mm':>8} {'y mm':>8} {'z mm':>8} {'roll':>8} {'pitch':>8} {'yaw':>8}  " \
               f"{'spread mm':>9} {'deg':>6} {'reproj px':>9}"
        if truth is not None:
            head += f"  {'err mm':>7} {'err deg':>7}"
        lines.append(head)
        for m in self.methods:
            rpy = Rotation.from_matrix(m.R_tc).as_euler("xyz", degrees=True)
            row = (f"{m.name:<11} " + " ".join(f"{v * 1e3:8.2f}" for v in m.t_tc_m) + " "
                   + " ".join(f"{v:8.3f}" for v in rpy)
                   + f"  {m.spread_mm:9.3f} {m.spread_deg:6.3f} {m.reprojection_px:9.3f}")
            if truth is not None:
                e_mm, e_deg = mount_error(m.R_tc, m.t_tc_m, *truth)
                row += f"  {e_mm:7.3f} {e_deg:7.3f}"
            lines.append(row)
        lines.append(f"chosen: {self.best.name} (least reprojection error)")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {"format": "fusegrasp.handeye/1", "mount": self.best.to_dict(),
                "methods": [m.to_dict() for m in self.methods], "K": self.K.tolist(), "dist": self.dist.ravel().tolist(),
                "views_used": self.used, "views_rejected": {str(k): v for k, v in self.rejected.items()},
                "second_axis_deg": self.second_axis_deg, "board_pose_world": self.best.T_wb.tolist(),
                "intrinsics_rms_px": self.intrinsics_rms_px}


# ----------------------------------------------------------------------------------------- geometry
def _T(R, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.ravel(t)
    return T


def _quat_R(q_wxyz) -> np.ndarray:
    q = np.asarray(q_wxyz, float)
    return Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()


def _R_quat(R) -> tuple:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return tuple(float(v) for v in (q if w >= 0 else -q))


def mount_matrix(mount: CameraMountConfig) -> tuple[np.ndarray, np.ndarray]:
    return (Rotation.from_euler("xyz", mount.rpy_deg, degrees=True).as_matrix(), np.asarray(mount.position_m, float))


def mount_error(R, t, R_true, t_true) -> tuple[float, float]:
    """Position error (mm) and rotation angle (degrees) of a mount against the truth."""
    e_mm = float(np.linalg.norm(np.asarray(t) - np.asarray(t_true)) * 1e3)
    e_deg = float(np.degrees(Rotation.from_matrix(np.asarray(R_true).T @ np.asarray(R)).magnitude()))
    return e_mm, e_deg


def board_pose_on_table(centre_xy_m=(0.0, 0.0), yaw_deg: float = 0.0, board: Checkerboard = DEFAULT_BOARD,
                        table_z_m: float = 0.0) -> np.ndarray:
    """4 × 4 ``T_w_b`` of the board lying printed side up on the table, its centre at ``centre_xy_m``, its
    x axis turned ``yaw_deg`` from world x (board z into the table, so board y is world −y at yaw 0)."""
    R = Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix() @ np.diag([1.0, -1.0, -1.0])
    centre = np.array([centre_xy_m[0], centre_xy_m[1], table_z_m])
    return _T(R, centre - R @ board.centre_m)


# ------------------------------------------------------------------------------------------ planning
def plan_views(cfg: Config, *, board_centre_m=(0.0, 0.0, 0.0), distance_m: float = 0.40, n_views: int = 15,
               tilt_deg: tuple[float, float] = (12.0, 22.0), yaw_deg: float = 40.0,
               mount: CameraMountConfig | None = None, tilt_axes: str = "xy") -> list[ViewPlan]:
    """Tool poses that look at the board centre from ``distance_m``, the tool tilted by ``tilt_deg``
    (alternating) about horizontal axes spread round the circle and yawed by −``yaw_deg``, 0, +``yaw_deg``
    in turn; the first view straight down. ``mount`` (default ``cfg.camera``) aims the camera; a rough
    mount only moves the board in the image. ``tilt_axes``: "xy" (the planner's set), or "none" (yaw
    only: a degenerate set, for showing the refusal). Not checked here: :func:`check_plan`."""
    R_m, t_m = mount_matrix(mount if mount is not None else cfg.camera)
    b = np.asarray(board_centre_m, float)
    plans = []
    for i in range(n_views):
        yaw = (0.0, -yaw_deg, yaw_deg)[i % 3]
        if i == 0 or tilt_axes == "none":
            swing = Rotation.identity()
        else:
            phi = 2 * np.pi * (i - 1) / max(1, n_views - 1) * 2.0     # tilt directions go twice round
            tilt = np.radians(tilt_deg[i % 2])
            swing = Rotation.from_rotvec(tilt * np.array([np.cos(phi), np.sin(phi), 0.0]))
        R_wt = (swing * Rotation.from_euler("z", yaw if i else 0.0, degrees=True)).as_matrix()
        R_wc = R_wt @ R_m
        cam = b - distance_m * R_wc[:, 2]
        plans.append(ViewPlan(tuple(float(v) for v in cam - R_wt @ t_m), _R_quat(R_wt)))
    return plans


def check_plan(plans: list[ViewPlan], cfg: Config, speed_m_s: float | None = None) -> None:
    """Every planned pose against ``cfg.workspace`` (position box, tilt cone, yaw range, speed): the first
    that breaks a limit raises :class:`~fusegrasp.links.arm.WorkspaceError` naming the view and the limit."""
    for i, p in enumerate(plans):
        check_target(p.xyz_m, cfg.workspace, quat_wxyz=p.quat_wxyz, speed_m_s=speed_m_s, label=f"hand-eye view {i}")


# ----------------------------------------------------------------------------------------- detection
def _grey(image: np.ndarray) -> np.ndarray:
    import cv2

    a = np.asarray(image)
    if a.ndim == 3:
        a = cv2.cvtColor(a, cv2.COLOR_RGB2GRAY)
    if a.dtype != np.uint8:
        raise ValueError(f"colour frame of type {a.dtype}: expected 8-bit")
    return a


def detect_corners(image: np.ndarray, board: Checkerboard = DEFAULT_BOARD) -> np.ndarray | None:
    """(N, 2) float64 inner corners in the board's order, or None when the whole board is not seen."""
    import cv2

    g = _grey(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    ok, c = cv2.findChessboardCorners(g, board.pattern_size, flags=flags)
    if not ok:
        return None
    # sub-pixel: the window a little under half a square (the squares are ≳ 20 px at the planned distance)
    c = cv2.cornerSubPix(g, c, (5, 5), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3))
    c = c.reshape(board.rows, board.cols, 2).astype(np.float64)
    # the grid may come from any corner: make it right-handed in the image (board z away from the camera)
    def handed(g_):
        du, dv = g_[0, 1] - g_[0, 0], g_[1, 0] - g_[0, 0]
        return du[0] * dv[1] - du[1] * dv[0] > 0
    if not handed(c):
        c = c[:, ::-1]
    # ... and start at the corner whose outer square is black (the board is not symmetric under a half turn)
    if _outer_square_level(g, c, board) > _outer_square_level(g, c[::-1, ::-1], board):
        c = c[::-1, ::-1]
    return c.reshape(-1, 2)


def _outer_square_level(g: np.ndarray, grid: np.ndarray, board: Checkerboard) -> float:
    """Mean grey level at the centre of the square diagonally outside ``grid[0, 0]``."""
    p = grid[0, 0] - 0.5 * (grid[0, 1] - grid[0, 0]) - 0.5 * (grid[1, 0] - grid[0, 0])
    u, v = int(round(p[0])), int(round(p[1]))
    r = 2
    patch = g[max(0, v - r):v + r + 1, max(0, u - r):u + r + 1]
    return float(patch.mean()) if patch.size else 255.0


# ------------------------------------------------------------------------------------------- solving
def check_rotations(quats_wxyz, min_second_axis_deg: float = MIN_SECOND_AXIS_DEG) -> float:
    """The rms rotation (degrees) of the view set about its second principal axis; raises
    :class:`HandEyeError` when it is below ``min_second_axis_deg`` (rotations about one axis only)."""
    Rs = Rotation.from_quat(np.asarray(quats_wxyz, float)[:, [1, 2, 3, 0]])
    n = len(Rs)
    vecs = [(Rs[i].inv() * Rs[j]).as_rotvec() for i in range(n) for j in range(i + 1, n)]
    V = np.asarray(vecs)
    s = np.linalg.svd(V, full_matrices=False, compute_uv=False) / math.sqrt(len(V)) if len(V) else np.zeros(3)
    s = np.concatenate([s, np.zeros(3 - len(s))])
    second = float(np.degrees(s[1]))
    if second < min_second_axis_deg:
        axis = np.linalg.svd(V, full_matrices=False)[2][0] if len(V) and s[0] > 0 else np.array([0.0, 0.0, 1.0])
        axis = np.round(axis * np.sign(axis[np.argmax(np.abs(axis))]), 2) + 0.0     # one sign, no "-0.00"
        raise HandEyeError(f"degenerate pose set: the rotations between the views turn about one axis only "
                           f"({', '.join(f'{v:+.2f}' for v in axis)} in the tool frame; about any other axis "
                           f"{second:.1f}° rms, need ≥ {min_second_axis_deg:g}°), so the mount's offset along "
                           "that axis cannot be found: use views tilted about two horizontal axes (the planner's)")
    return second


def _pnp(obj, corners, K, dist):
    import cv2

    ok, rvec, tvec = cv2.solvePnP(obj, corners, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return None
    ok, rvec, tvec = cv2.solvePnP(obj, corners, K, dist, rvec, tvec, useExtrinsicGuess=True,
                                  flags=cv2.SOLVEPNP_ITERATIVE)
    return (cv2.Rodrigues(rvec)[0], tvec.ravel()) if ok else None


def _project(obj, T_cb, K, dist):
    import cv2

    rvec = cv2.Rodrigues(T_cb[:3, :3])[0]
    return cv2.projectPoints(obj.astype(np.float64), rvec, T_cb[:3, 3], K, dist)[0].reshape(-1, 2)


def _score(name, R, t, T_wt, T_cb, obj, corners, K, dist, board) -> MethodResult:
    X = _T(R, t)
    T_wb = np.array([Tw @ X @ Tc for Tw, Tc in zip(T_wt, T_cb)])
    centres = T_wb[:, :3, :3] @ board.centre_m + T_wb[:, :3, 3]
    mean_c = centres.mean(0)
    rots = Rotation.from_matrix(T_wb[:, :3, :3])
    mean_R = rots.mean()
    d_mm = np.linalg.norm(centres - mean_c, axis=1) * 1e3
    d_deg = np.degrees((mean_R.inv() * rots).magnitude())
    Tm = _T(mean_R.as_matrix(), mean_c - mean_R.as_matrix() @ board.centre_m)
    err = [np.linalg.norm(_project(obj, np.linalg.inv(Tw @ X) @ Tm, K, dist) - c, axis=1)
           for Tw, c in zip(T_wt, corners)]
    rep = float(np.sqrt(np.mean(np.concatenate(err) ** 2)))
    return MethodResult(name, R, np.asarray(t, float).ravel(), float(np.sqrt(np.mean(d_mm ** 2))),
                        float(np.sqrt(np.mean(d_deg ** 2))), rep, d_mm, d_deg, Tm)


def solve_hand_eye(views: list[View], K, dist=None, *, board: Checkerboard = DEFAULT_BOARD,
                   calibrate_intrinsics: bool = False, image_size: tuple[int, int] | None = None,
                   min_views: int = MIN_VIEWS) -> HandEyeResult:
    """The mount from captured views (corners detected here when a view has an image but no corners).

    Raises :class:`HandEyeError` when fewer than ``min_views`` views show the board, or the pose set is
    degenerate (:func:`check_rotations`)."""
    import cv2

    K = np.asarray(K, float).copy()
    dist = np.zeros(5) if dist is None else np.asarray(dist, float).ravel().copy()
    obj = board.object_points()
    rejected: dict[int, str] = {}
    for i, v in enumerate(views):
        if v.corners is None and v.image is not None:
            v.corners = detect_corners(v.image, board)
        if v.corners is None:
            rejected[i] = (f"the {board.cols} x {board.rows} checkerboard was not found in "
                           f"{v.image_file or 'the frame'}")
    used = [i for i in range(len(views)) if i not in rejected]
    if not used:
        raise HandEyeError(f"the target was never found in any of the {len(views)} views: check that the "
                           f"{board.cols} x {board.rows} inner-corner board is in view, lit and flat "
                           "(--cols/--rows must count inner corners)")
    if len(used) < min_views:
        raise HandEyeError(f"too few views: the target was found in {len(used)} of {len(views)} views, "
                           f"at least {min_views} are needed"
                           + (f" ({len(rejected)} rejected: target not found)" if rejected else ""))
    second = check_rotations([views[i].quat_wxyz for i in used])
    corners = [views[i].corners for i in used]
    K0 = K.copy()
    rms_intr = None
    if calibrate_intrinsics:
        if image_size is None:
            raise ValueError("calibrate_intrinsics needs the image size")
        flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST)
        rms_intr, K, dist, _, _ = cv2.calibrateCamera([obj] * len(used), [c.astype(np.float32) for c in corners],
                                                      tuple(image_size), K.copy(), dist.copy(), flags=flags)
        dist = np.asarray(dist, float).ravel()
        rms_intr = float(rms_intr)
    T_wt, T_cb, keep = [], [], []
    for i, c in zip(used, corners):
        pose = _pnp(obj, c, K, dist)
        if pose is None:
            rejected[i] = "no board pose from its corners (solvePnP failed)"
            continue
        v = views[i]
        T_wt.append(_T(_quat_R(v.quat_wxyz), v.xyz_m))
        T_cb.append(_T(*pose))
        keep.append(i)
    if len(keep) < min_views:
        raise HandEyeError(f"too few views: {len(keep)} usable of {len(views)}, at least {min_views} are needed")
    corners = [views[i].corners for i in keep]
    flag = {"tsai": cv2.CALIB_HAND_EYE_TSAI, "park": cv2.CALIB_HAND_EYE_PARK, "horaud": cv2.CALIB_HAND_EYE_HORAUD,
            "andreff": cv2.CALIB_HAND_EYE_ANDREFF, "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}
    results = []
    for name in METHODS:
        try:
            R, t = cv2.calibrateHandEye([T[:3, :3] for T in T_wt], [T[:3, 3] for T in T_wt],
                                        [T[:3, :3] for T in T_cb], [T[:3, 3] for T in T_cb], method=flag[name])
        except cv2.error as exc:
            log.warning("hand-eye method %s failed: %s", name, str(exc).strip().splitlines()[-1])
            continue
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            log.warning("hand-eye method %s gave no finite answer", name)
            continue
        results.append(_score(name, R, t, T_wt, T_cb, obj, corners, K, dist, board))
    if not results:
        raise HandEyeError("no hand-eye method gave a finite mount (the views' poses are inconsistent)")
    best = min(results, key=lambda m: m.reprojection_px)
    return HandEyeResult(results, best, K, dist, keep, rejected, second,
                         intrinsics_rms_px=rms_intr, intrinsics_initial=K0)


# --------------------------------------------------------------------------------- capture and files
def capture_views(arm, grab, plans: list[ViewPlan], cfg: Config, *, speed_m_s: float = 0.1,
                  settle_s: float = 0.3, progress=None) -> list[View]:
    """Visit ``plans`` with ``arm`` (an :class:`~fusegrasp.links.arm.ArmLink`), ``grab()`` a colour frame at
    each (an (H, W, 3) uint8 RGB array) and keep the arm's reported pose. Every pose is checked against the
    workspace first: a pose outside it raises before the arm moves at all."""
    check_plan(plans, cfg, speed_m_s=speed_m_s)
    views = []
    for i, p in enumerate(plans):
        arm.move_to(p.xyz_m, p.quat_wxyz, speed_m_s=speed_m_s)     # raises if the arm refuses or stalls
        time.sleep(settle_s)
        pose = arm.latest()
        views.append(View(np.asarray(pose.xyz_m, float), np.asarray(pose.quat_wxyz, float), image=grab()))
        if progress is not None:
            progress(i)
    return views


def save_views(folder, views: list[View], intrinsics: dict) -> Path:
    """Write the views (PNG per frame) and ``views.json`` (poses, file names, the device's colour intrinsics
    as librealsense names them)."""
    import cv2

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, v in enumerate(views):
        name = v.image_file or f"view_{i:02d}.png"
        if v.image is not None:
            img = v.image if v.image.ndim == 2 else cv2.cvtColor(v.image, cv2.COLOR_RGB2BGR)
            if not cv2.imwrite(str(folder / name), img):
                raise OSError(f"{folder / name}: could not write the frame")
        rows.append({"image": name, "tool_xyz_m": np.asarray(v.xyz_m, float).tolist(),
                     "tool_quat_wxyz": np.asarray(v.quat_wxyz, float).tolist()})
    path = folder / "views.json"
    path.write_text(json.dumps({"format": VIEWS_FORMAT, "intrinsics": intrinsics, "views": rows}, indent=1))
    return path


def load_views(folder) -> tuple[list[View], dict]:
    """The views of a folder written by :func:`save_views` (images read) and its intrinsics dict."""
    import cv2

    folder = Path(folder)
    path = folder / "views.json"
    try:
        d = json.loads(path.read_text())
    except FileNotFoundError:
        raise HandEyeError(f"{folder}: no views.json (capture the views with `fusegrasp calibrate-hand-eye "
                           "--capture`, or simulate them)") from None
    except json.JSONDecodeError as exc:
        raise HandEyeError(f"{path}: not JSON ({exc})") from None
    if not isinstance(d, dict) or d.get("format") != VIEWS_FORMAT:
        raise HandEyeError(f"{path}: not a views file (format {VIEWS_FORMAT!r} expected)")
    views = []
    for i, r in enumerate(d.get("views", [])):
        try:
            xyz = np.asarray(r["tool_xyz_m"], float)
            q = np.asarray(r["tool_quat_wxyz"], float)
            name = str(r["image"])
        except (KeyError, TypeError, ValueError) as exc:
            raise HandEyeError(f"{path}: view {i} is malformed ({exc})") from None
        if xyz.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(q))):
            raise HandEyeError(f"{path}: view {i}: tool pose must be 3 finite positions and a w x y z quaternion")
        if abs(np.linalg.norm(q) - 1) > 1e-3:
            raise HandEyeError(f"{path}: view {i}: the quaternion {q.tolist()} is not a unit quaternion")
        img = cv2.imread(str(folder / name), cv2.IMREAD_COLOR)
        if img is None:
            raise HandEyeError(f"{path}: view {i}: image {folder / name} is missing or not an image")
        views.append(View(xyz, q, image=cv2.cvtColor(img, cv2.COLOR_BGR2RGB), image_file=name))
    return views, d.get("intrinsics")


def mount_to_config(cfg: Config, R_tc, t_tc_m) -> Config:
    """``cfg`` with ``[camera]`` set to the mount (camera → tool rotation as extrinsic x-y-z degrees)."""
    rpy = Rotation.from_matrix(np.asarray(R_tc, float)).as_euler("xyz", degrees=True)
    return cfg.replace(camera={"position_m": tuple(float(v) for v in t_tc_m),
                               "rpy_deg": tuple(float(round(v, 6)) for v in rpy)})
