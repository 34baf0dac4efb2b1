"""The radar's mount on the flange, from the reflector scan the radar calibration makes.

The channel calibration (:mod:`fusegrasp.radar.calibrate_scan`) triangulates the reflector from the
antenna positions the configuration gives (``[antenna]``: the TX and RX in the frame of the arm's pose
stream). If the board sits ``δ`` away from where ``[antenna]`` puts it, every antenna is ``R_s·δ`` away
from where the host thinks (``R_s``: the tool's orientation during the scan, constant on a raster), and
the triangulated reflector comes out ``R_s·δ`` short of its true place: the image is shifted by it and
focused ``δ_z`` off. With the reflector's true position measured another way — the camera's calibrated
view of the printed target it stands on (the hand-eye result's board pose), or a tape measure —

    δ = R_sᵀ (p_true − p_triangulated)

and ``[antenna]`` shifted by ``δ`` puts the radar where it is. Its height is the triangulated one, which
the hyperbola's curvature over the aperture separates from the common range bias (docs/calibration.md
§3: σ ≈ 0.2 mm on a 24 × 24 cm raster, 0.06 mm on the default one). Only the translation is measured:
a turn of the board about the tool's axes is not (the array is taken to lie along tool y).

With the camera's mount, the radar-to-camera transform that the radar inputs use follows: the camera
centre in the radar's frame is ``t_cam − r_radar`` (both in the tool frame, the radar's axes the tool's).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..config.schema import Config

__all__ = ["RadarMount", "radar_mount", "reflector_from_board", "radar_reference_m", "MAX_MOUNT_CORRECTION_M"]

#: a correction larger than this is a wrong reflector position (or a wrong scan), not a mount error: a
#: radar bolted to the wrist is off its drawing by millimetres to a few centimetres
MAX_MOUNT_CORRECTION_M = 0.10


@dataclass
class RadarMount:
    correction_m: np.ndarray        # δ in the tool frame
    reference_m: np.ndarray         # the radar's reference (TX1) in the tool frame, after the correction
    previous_reference_m: np.ndarray
    triangulated_m: np.ndarray      # where the radar put the reflector (world)
    reflector_m: np.ndarray         # where it is (world)
    camera_in_radar_m: np.ndarray   # the camera centre in the radar's frame (tool axes)

    def summary(self) -> str:
        mm = lambda v: "[" + ", ".join(f"{x * 1e3:+.2f}" for x in v) + "] mm"   # noqa: E731
        return "\n".join([
            f"reflector triangulated at {mm(self.triangulated_m)}, measured at {mm(self.reflector_m)}",
            f"radar mount correction {mm(self.correction_m)} (|δ| {np.linalg.norm(self.correction_m) * 1e3:.2f} mm, "
            "tool frame)",
            f"radar reference (TX1) {mm(self.previous_reference_m)} -> {mm(self.reference_m)} in the tool frame",
            f"camera centre in the radar's frame {mm(self.camera_in_radar_m)}"])

    def to_dict(self) -> dict:
        return {k: np.asarray(getattr(self, k)).tolist() for k in
                ("correction_m", "reference_m", "previous_reference_m", "triangulated_m", "reflector_m",
                 "camera_in_radar_m")}

    def apply(self, cfg: Config) -> Config:
        """``cfg`` with every antenna moved by the correction (the pose stream's frame is unchanged)."""
        d = self.correction_m
        shift = lambda pts: tuple(tuple(float(a + b) for a, b in zip(p, d)) for p in pts)   # noqa: E731
        return cfg.replace(antenna={"tx_m": shift(cfg.antenna.tx_m), "rx_m": shift(cfg.antenna.rx_m)})


def radar_reference_m(cfg: Config) -> np.ndarray:
    """The radar's reference point in the tool frame: its first TX antenna."""
    return np.asarray(cfg.antenna.tx_m[0], float)


def reflector_from_board(T_wb, board_point_m) -> np.ndarray:
    """A point given in the printed target's frame (x, y along the board, z into the table: a reflector's
    phase centre 5 cm above the sheet is z = −0.05) in the world, from the board's pose."""
    T = np.asarray(T_wb, float)
    return T[:3, :3] @ np.asarray(board_point_m, float) + T[:3, 3]


def radar_mount(cfg: Config, triangulated_m, reflector_m, scan_quat_wxyz=(1.0, 0.0, 0.0, 0.0)) -> RadarMount:
    """The mount correction from one reflector scan (see the module's text). Raises ValueError when the
    correction exceeds :data:`MAX_MOUNT_CORRECTION_M` or a position is not finite."""
    p_est = np.asarray(triangulated_m, float).ravel()
    p_true = np.asarray(reflector_m, float).ravel()
    if p_est.shape != (3,) or p_true.shape != (3,) or not (np.all(np.isfinite(p_est)) and np.all(np.isfinite(p_true))):
        raise ValueError(f"radar mount: the reflector positions must be 3 finite numbers, got {p_est}, {p_true}")
    q = np.asarray(scan_quat_wxyz, float)
    R_s = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()
    delta = R_s.T @ (p_true - p_est)
    if np.linalg.norm(delta) > MAX_MOUNT_CORRECTION_M:
        raise ValueError(f"radar mount: the reflector was triangulated {np.linalg.norm(delta) * 1e3:.0f} mm from "
                         f"where it was measured ({np.round(p_est, 4).tolist()} against {np.round(p_true, 4).tolist()} m); "
                         f"more than {MAX_MOUNT_CORRECTION_M * 1e3:.0f} mm is a wrong reflector position or scan, "
                         "not a mount error")
    ref0 = radar_reference_m(cfg)
    ref = ref0 + delta
    cam = np.asarray(cfg.camera.position_m, float) - ref
    return RadarMount(delta, ref, ref0, p_est, p_true, cam)
