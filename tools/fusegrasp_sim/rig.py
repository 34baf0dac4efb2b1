"""The simulated rig for the hand-eye calibration: the wrist camera's frames of the printed target.

The arm's tool visits the planned poses (``fusegrasp.calib.handeye.plan_views``); the camera, on a known
mount, sees the checkerboard on its A4 sheet lying on the table. Each frame is ray-cast per pixel onto the
table plane (:func:`~fusegrasp_sim.rgbd.camera.pixel_rays`, 2 × 2 rays a pixel for the edges' partial
coverage), shaded by the paper's and the table's albedo, blurred a little (defocus), gamma-encoded, with
Gaussian read noise. What the calibration is given is not the truth: the reported tool poses carry the
arm's repeatability noise, and the "device" intrinsics differ from those the frames were rendered with.

    python -m fusegrasp_sim.rig --out out/rig_views     # views.json + PNGs + truth.json
"""
from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter
from scipy.spatial.transform import Rotation

from fusegrasp.calib.handeye import View, board_pose_on_table, mount_matrix, plan_views, save_views
from fusegrasp.calib.target import A4_LANDSCAPE_MM, DEFAULT_BOARD, Checkerboard
from fusegrasp.config import default_config
from fusegrasp.config.schema import CameraMountConfig

from .rgbd.camera import D435_COLOR_640, CameraPose, Intrinsics, pixel_rays

__all__ = ["TRUE_MOUNT", "RigTruth", "render_target", "simulate_views", "main"]

#: the simulated rig's camera mount: 6 cm beside and 3 cm above the radar's reference, a few degrees off
#: the nominal downward look (what a bracket drilled by hand gives)
TRUE_MOUNT = CameraMountConfig(position_m=(0.062, -0.018, 0.034), rpy_deg=(178.2, 1.7, -2.9))
PAPER_ALBEDO, BLACK_ALBEDO, TABLE_ALBEDO = 0.85, 0.04, 0.30


@dataclass
class RigTruth:
    mount: CameraMountConfig
    T_wb: np.ndarray
    intrinsics: Intrinsics          # what the frames were rendered with
    device_intrinsics: Intrinsics   # what the calibration is told

    def to_dict(self) -> dict:
        return {"mount": {"position_m": list(self.mount.position_m), "rpy_deg": list(self.mount.rpy_deg)},
                "board_pose_world": self.T_wb.tolist(), "intrinsics": self.intrinsics.to_dict(),
                "device_intrinsics": self.device_intrinsics.to_dict()}


def render_target(intr: Intrinsics, pose: CameraPose, T_wb: np.ndarray, rng: np.random.Generator, *,
                  board: Checkerboard = DEFAULT_BOARD, noise_dn: float = 2.0, blur_px: float = 0.6,
                  supersample: int = 2, brightness: float = 1.0) -> np.ndarray:
    """(H, W, 3) uint8 RGB frame of the board on the table from the camera ``pose``."""
    s = supersample
    off = (np.arange(s) + 0.5) / s - 0.5
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(float)
    acc = np.zeros((intr.height, intr.width))
    R_bw, t_wb = T_wb[:3, :3].T, T_wb[:3, 3]
    paper_half = np.array(A4_LANDSCAPE_MM) / 2e3
    for dv in off:
        for du in off:
            o, d, _ = pixel_rays(intr, pose, rows=v + dv, cols=u + du)
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = (t_wb[2] - o[2]) / d[..., 2]
            P = o + lam[..., None] * d
            pb = (P - t_wb) @ R_bw.T                    # board frame
            rel = pb[..., :2] - board.centre_m[:2]
            on_paper = (np.abs(rel[..., 0]) <= paper_half[0]) & (np.abs(rel[..., 1]) <= paper_half[1])
            alb = np.where(on_paper, PAPER_ALBEDO, TABLE_ALBEDO)
            alb = np.where(board.is_black(pb[..., 0], pb[..., 1]), BLACK_ALBEDO, alb)
            acc += np.where(lam > 0, alb, 0.0)
    lin = gaussian_filter(acc / (s * s), blur_px) * brightness
    dn = 255.0 * np.clip(lin, 0, 1) ** (1 / 2.2) + rng.normal(0, noise_dn, lin.shape)
    grey = np.clip(np.rint(dn), 0, 255).astype(np.uint8)
    return np.repeat(grey[..., None], 3, axis=2)


def simulate_views(*, mount: CameraMountConfig = TRUE_MOUNT, seed: int = 0, n_views: int = 15,
                   pose_noise_m: float = 5e-5, pose_noise_deg: float = 0.01, intrinsics_error: float = 0.008,
                   principal_error_px: float = 3.0, board_xy_m=(0.02, -0.03), board_yaw_deg: float = 8.0,
                   tilt_axes: str = "xy", cfg=None, hide=()) -> tuple[list[View], RigTruth]:
    """Views of the target as the calibration would capture them, and the truth.

    The plan is aimed with the configuration's placeholder mount (the user's first run: no measurement
    yet); the frames are rendered from the true mount. ``intrinsics_error``: the device's focal lengths
    are this fraction larger than the true ones, its principal point ``principal_error_px`` off;
    ``hide``: view indices whose frame shows no target (a hand in front of the camera: a blank frame)."""
    cfg = cfg or default_config()
    rng = np.random.default_rng(seed)
    T_wb = board_pose_on_table(board_xy_m, board_yaw_deg)
    centre = T_wb[:3, :3] @ DEFAULT_BOARD.centre_m + T_wb[:3, 3]
    plans = plan_views(cfg, board_centre_m=centre, n_views=n_views, tilt_axes=tilt_axes)
    R_m, t_m = mount_matrix(mount)
    intr = D435_COLOR_640
    dev = Intrinsics(intr.fx * (1 + intrinsics_error), intr.fy * (1 + intrinsics_error),
                     intr.cx + principal_error_px, intr.cy - principal_error_px, intr.width, intr.height)
    views = []
    for i, p in enumerate(plans):
        q = np.asarray(p.quat_wxyz)
        R_wt = Rotation.from_quat(q[[1, 2, 3, 0]])
        # the arm stops near the commanded pose (repeatability) and reports where it is, with its own noise
        R_true = Rotation.from_rotvec(np.radians(pose_noise_deg) * rng.normal(size=3)) * R_wt
        p_true = np.asarray(p.xyz_m) + rng.normal(0, pose_noise_m, 3)
        R_rep = Rotation.from_rotvec(np.radians(pose_noise_deg) * rng.normal(size=3)) * R_true
        p_rep = p_true + rng.normal(0, pose_noise_m, 3)
        Rt = R_true.as_matrix()
        cam = CameraPose(Rt @ R_m, p_true + Rt @ t_m)
        if i in hide:
            img = np.full((intr.height, intr.width, 3), 40, np.uint8)
        else:
            img = render_target(intr, cam, T_wb, rng)
        x, y, z, w = R_rep.as_quat()
        views.append(View(p_rep, np.array([w, x, y, z]) * (1 if w >= 0 else -1), image=img))
    return views, RigTruth(mount, T_wb, intr, dev)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fusegrasp_sim.rig", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="out/rig_views", help="folder for views.json, the frames and truth.json")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--views", type=int, default=15)
    ap.add_argument("--intrinsics-error", type=float, default=0.008, help="device focal length error (fraction)")
    ap.add_argument("--degenerate", action="store_true", help="yaw-only views (no tilt): a degenerate set")
    a = ap.parse_args(argv)
    views, truth = simulate_views(seed=a.seed, n_views=a.views, intrinsics_error=a.intrinsics_error,
                                  tilt_axes="none" if a.degenerate else "xy")
    out = Path(a.out)
    save_views(out, views, {"color": truth.device_intrinsics.to_dict()})
    (out / "truth.json").write_text(json.dumps(truth.to_dict(), indent=1))
    print(f"wrote {len(views)} views to {out} (truth in {out / 'truth.json'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
