"""The files a simulated rig hands the host: its radar calibration and a camera capture session.

* :func:`ideal_calibration`: unit channels, no delays, and the simulator's own radar full scale for the
  configuration's raster (what ``fusegrasp calibrate --reflector-edge`` measures on a real rig);
* :func:`write_capture`: a capture session with the topics ``fusegrasp record`` writes for the camera — the
  intrinsics, one colour and one Z16 depth frame (registered), and the arm's pose around the frame at 1 kHz.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["ideal_calibration", "write_capture"]


def ideal_calibration(cfg, *, latency_s: float = 0.0, source: str = "simulated rig (ideal channels)"):
    """A :class:`fusegrasp.radar.calibration.CalibrationParams` of an ideal rig for ``cfg``'s raster."""
    from fusegrasp.radar.calibration import CalibrationParams
    from fusegrasp.radar.full_scale import raster_fingerprint

    from .radar_image.fast import make_psf_bank, radar_full_scale

    fs = radar_full_scale(make_psf_bank(cfg, (0.0,), np.random.default_rng(0), node_step_m=None))
    return CalibrationParams(np.ones(8, complex), np.zeros(8), 0.0, np.zeros(3), 62e9, full_scale=fs,
                             diagnostics={"latency_s": float(latency_s), "source": source,
                                          "full_scale": {"raster": raster_fingerprint(cfg)}})


def write_capture(path, cfg, intrinsics: dict, rgb: np.ndarray, depth_m: np.ndarray, tool_xyz_m, tool_quat_wxyz, *,
                  t_s: float = 100.0) -> Path:
    """Write the capture session ``path``: ``intrinsics`` (``width``, ``height``, ``fx``, ``fy``, ``ppx``,
    ``ppy``: the colour camera's, the depth registered to it), ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W)
    metres (NaN or 0: no depth), the arm still at the tool pose for ±0.25 s around the frame at ``t_s``."""
    from fusegrasp.session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, SessionWriter

    d = {k: intrinsics[k] for k in ("width", "height", "fx", "fy", "ppx", "ppy")}
    with SessionWriter(path, config=cfg) as w:
        w.write_json(TOPIC_INTRINSICS, {"depth": d, "color": d, "depth_scale": 0.001,
                                        "depth_to_color": {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1],
                                                           "translation": [0, 0, 0]}})
        w.write_image(TOPIC_COLOR, rgb, b"RGB8", 7, t_s, t_s)
        w.write_image(TOPIC_DEPTH, np.round(np.nan_to_num(depth_m) * 1000).astype(np.uint16), b"Z16 ", 7, t_s, t_s)
        for i, t in enumerate(np.arange(t_s - 0.25, t_s + 0.25, 0.001)):
            w.write_pose(i, t + 5.0, t, tool_xyz_m, tool_quat_wxyz)
    return Path(path)
