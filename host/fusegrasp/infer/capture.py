"""An RGB-D capture from a recorded session, as the depth networks take it.

``fusegrasp record`` writes the camera's colour and depth frames, its intrinsics and the arm's poses
into a session. A capture is one colour frame with the depth frame nearest in time: the depth
reprojected into the colour camera (``links.camera.align_depth``, as ``rs.align``), both cropped to
the networks' 4:3 and resized to 320 × 240 (colour by area averaging, depth by nearest neighbour:
averaging across a depth edge or a hole would invent depths), the colour intrinsics cropped and
scaled with them, and the camera's pose from the arm's pose at the frame's time and the configured
mount (:func:`~fusegrasp.infer.camera_pose`).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera_pose import camera_pose
from .preprocess import IMAGE_SIZE
from .radar_view import scale_intrinsics

#: A depth frame belongs to a colour frame when their host times are this close.
MAX_PAIR_GAP_S = 0.05
#: The arm pose used must be this close in time to the frame, and the arm this still around it.
MAX_POSE_GAP_S = 0.05
STILL_WINDOW_S = 0.1
MAX_MOTION_M = 0.002


@dataclass
class Capture:
    rgb: np.ndarray            # (240, 320, 3) uint8, RGB
    depth_m: np.ndarray        # (240, 320) float32, metres in the colour camera's pixels (0 = none)
    K: np.ndarray              # (3, 3) intrinsics of that 320 × 240 image
    R_wc: np.ndarray           # camera → world rotation (world: the radar image's frame, table at z = 0)
    position_m: np.ndarray     # camera centre in the world
    host_time_s: float
    frame_number: int


def to_rgb(image: np.ndarray, fmt: bytes) -> np.ndarray:
    """A colour frame in RGB8 from the session formats RGB8, BGR8 and YUYV."""
    if fmt == b"RGB8":
        return np.ascontiguousarray(image)
    if fmt == b"BGR8":
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    if fmt == b"YUYV":
        return cv2.cvtColor(image, cv2.COLOR_YUV2RGB_YUYV)
    raise ValueError(f"colour frame format {fmt!r} is not RGB8, BGR8 or YUYV")


def fit_to_network(rgb: np.ndarray, depth_m: np.ndarray, K) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Crop an (H, W) colour + registered depth pair to 4:3 about its centre and resize to 320 × 240;
    the intrinsics follow (principal point shifted by the crop, all of K scaled by the resize)."""
    W, H = IMAGE_SIZE
    h, w = rgb.shape[:2]
    if depth_m.shape != (h, w):
        raise ValueError(f"depth {depth_m.shape} and colour {(h, w)} frames differ in size after alignment")
    cw, ch = min(w, h * W // H), min(h, w * H // W)
    x0, y0 = (w - cw) // 2, (h - ch) // 2
    K = np.array(K, float)
    K[0, 2] -= x0
    K[1, 2] -= y0
    K = scale_intrinsics(K, (cw, ch), (W, H))
    rgb_c = rgb[y0:y0 + ch, x0:x0 + cw]
    d_c = depth_m[y0:y0 + ch, x0:x0 + cw]
    rgb_o = cv2.resize(rgb_c, (W, H), interpolation=cv2.INTER_AREA) if (cw, ch) != (W, H) else rgb_c.copy()
    d_o = cv2.resize(d_c, (W, H), interpolation=cv2.INTER_NEAREST) if (cw, ch) != (W, H) else d_c.copy()
    return rgb_o, d_o.astype(np.float32), K


def capture_from_session(session, *, index: int = -1, mount=None) -> Capture:
    """The ``index``-th colour frame of ``session`` (default the last) as a :class:`Capture`. ``mount``:
    the camera mount (default the session configuration's ``[camera]``)."""
    from ..links.camera import align_depth, load_intrinsics_dict
    from ..session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS
    from ..sync.streams import pose_track_from_session

    where = str(session.path)
    intr_d = session.json(TOPIC_INTRINSICS)
    if intr_d is None:
        raise ValueError(f"{where}: no {TOPIC_INTRINSICS} message (record the camera with its intrinsics)")
    intr = load_intrinsics_dict(intr_d)
    colour = list(session.images(TOPIC_COLOR)) if TOPIC_COLOR in session.topics else []
    depth = list(session.images(TOPIC_DEPTH)) if TOPIC_DEPTH in session.topics else []
    if not colour or not depth:
        raise ValueError(f"{where}: {len(colour)} colour and {len(depth)} depth frames; a capture needs both")
    try:
        fn, t, _, fmt, img = colour[index]
    except IndexError:
        raise ValueError(f"{where}: no colour frame {index} (the session has {len(colour)})") from None
    dt = np.array([abs(d[1] - t) for d in depth])
    k = int(np.argmin(dt))
    if dt[k] > MAX_PAIR_GAP_S:
        raise ValueError(f"{where}: the depth frame nearest colour frame {fn} is {dt[k] * 1e3:.0f} ms away "
                         f"(at most {MAX_PAIR_GAP_S * 1e3:.0f} ms)")
    z16 = depth[k][4]
    rgb = to_rgb(img, fmt)
    ci = intr.get("color", intr["depth"])
    if "color" in intr_d:
        z16 = align_depth(z16, intr, rgb.shape[:2])
    elif z16.shape != rgb.shape[:2]:
        raise ValueError(f"{where}: the intrinsics have no colour camera, and the depth {z16.shape} and colour "
                         f"{rgb.shape[:2]} frames differ in size: cannot register them")
    depth_m = z16.astype(np.float32) * float(intr["depth_scale"])
    rgb320, d320, K320 = fit_to_network(rgb, depth_m, ci.K())

    arm = pose_track_from_session(session)
    gap = float(np.min(np.abs(arm.time_s - t)))
    if gap > MAX_POSE_GAP_S:
        raise ValueError(f"{where}: the arm pose nearest colour frame {fn} is {gap * 1e3:.0f} ms away "
                         f"(at most {MAX_POSE_GAP_S * 1e3:.0f} ms): record the arm during the capture")
    near = np.abs(arm.time_s - t) <= STILL_WINDOW_S
    moved = float(np.ptp(arm.xyz_m[near], axis=0).max()) if near.sum() > 1 else 0.0
    if moved > MAX_MOTION_M:
        raise ValueError(f"{where}: the arm moved {moved * 1e3:.1f} mm within ±{STILL_WINDOW_S * 1e3:.0f} ms of "
                         f"colour frame {fn}: capture with the arm still")
    xyz, q = arm.at(np.array([t]))
    R_wc, pos = camera_pose(xyz[0], q[0], mount if mount is not None else session.config.camera)
    return Capture(rgb320, d320, K320, R_wc, pos, float(t), int(fn))
