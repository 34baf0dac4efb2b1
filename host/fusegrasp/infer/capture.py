"""An RGB-D capture from a recorded session, as the depth networks take it.

``fusegrasp record`` writes the camera's colour and depth frames, its intrinsics and the arm's poses
into a session. A capture is one colour frame with the depth frame nearest in time (both stamped at
the host's receipt), the colour cropped to the networks' 4:3 about its centre and resized to 320 × 240
by area averaging, the colour intrinsics cropped and scaled with it, the depth projected from the depth
camera straight into that 320 × 240 grid (``links.camera.align_depth`` with the depth → colour
extrinsics; nearest surface wins; no resampling of depth values, which would invent depths across
edges and holes), and the camera's pose from the arm's pose at the frame's time and the configured
mount (:func:`~fusegrasp.infer.camera_pose`).

A capture session should be short (about a second): a session is read whole, and the recorder's
848 × 480 colour + depth stream is ≈ 60 MB/s against the host's 400 MB.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ..session import SessionError

from .camera_pose import camera_pose
from .preprocess import IMAGE_SIZE
from ..links.camera.intrinsics import scale_intrinsics

log = logging.getLogger(__name__)

#: A depth frame belongs to a colour frame when their host times are this close.
MAX_PAIR_GAP_S = 0.05
#: The arm pose used must be this close in time to the frame, and the arm this still around it.
MAX_POSE_GAP_S = 0.05
STILL_WINDOW_S = 0.1
MAX_MOTION_M = 0.002
MAX_TURN_DEG = 0.2            # 0.2° at 0.6 m moves the view ≈ 2 mm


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


def network_crop(size, K) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """The centred 4:3 window ``(x0, y0, w, h)`` of a ``size`` = (W, H) image and the intrinsics of that
    window resized to 320 × 240 (principal point shifted by the crop, then :func:`scale_intrinsics`)."""
    W, H = IMAGE_SIZE
    w, h = size
    cw, ch = min(w, h * W // H), min(h, w * H // W)
    x0, y0 = (w - cw) // 2, (h - ch) // 2
    K = np.array(K, float)
    K[0, 2] -= x0
    K[1, 2] -= y0
    return (x0, y0, cw, ch), scale_intrinsics(K, (cw, ch), (W, H))


def fit_colour(rgb: np.ndarray, K) -> tuple[np.ndarray, np.ndarray]:
    """An (H, W, 3) colour frame cropped to 4:3 and resized to 320 × 240 by area, and its intrinsics."""
    (x0, y0, cw, ch), K2 = network_crop((rgb.shape[1], rgb.shape[0]), K)
    c = rgb[y0:y0 + ch, x0:x0 + cw]
    out = cv2.resize(c, IMAGE_SIZE, interpolation=cv2.INTER_AREA) if (cw, ch) != IMAGE_SIZE else c.copy()
    return out, K2


def capture_from_session(session, *, index: int = -1, mount=None) -> Capture:
    """The ``index``-th colour frame of ``session`` (default the last) as a :class:`Capture`. ``mount``:
    the camera mount (default the session configuration's ``[camera]``)."""
    from ..links.camera import align_depth, intrinsics_from_dict
    from ..session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS
    from ..sync.streams import pose_track_from_session

    where = str(session.path)
    intr_d = session.json(TOPIC_INTRINSICS)
    if intr_d is None:
        raise ValueError(f"{where}: no {TOPIC_INTRINSICS} message (record the camera with its intrinsics)")
    if "depth" not in intr_d:
        raise ValueError(f"{where}: {TOPIC_INTRINSICS} has no 'depth' camera (keys: {sorted(intr_d)})")
    if "color" in intr_d and "depth_to_color" not in intr_d:
        raise ValueError(f"{where}: {TOPIC_INTRINSICS} has a colour camera but no 'depth_to_color' extrinsics: "
                         "without them the depth lands centimetres off the colour")
    try:
        intr = intrinsics_from_dict(intr_d)
    except (TypeError, KeyError, ValueError) as exc:
        raise ValueError(f"{where}: {TOPIC_INTRINSICS} is malformed: {exc}") from None
    # the frames' headers pick the pair; only those two frames' pixels are read from the file
    colour = session.image_headers(TOPIC_COLOR) if TOPIC_COLOR in session.topics else []
    depth = session.image_headers(TOPIC_DEPTH) if TOPIC_DEPTH in session.topics else []
    if not colour or not depth:
        raise ValueError(f"{where}: {len(colour)} colour and {len(depth)} depth frames; a capture needs both")
    try:
        fn, t, _, fmt, _ = colour[index]
    except IndexError:
        raise ValueError(f"{where}: no colour frame {index} (the session has {len(colour)})") from None
    dt = np.array([abs(d[1] - t) for d in depth])
    k = int(np.argmin(dt))
    if dt[k] > MAX_PAIR_GAP_S:
        raise ValueError(f"{where}: the depth frame nearest colour frame {fn} is {dt[k] * 1e3:.0f} ms away "
                         f"(at most {MAX_PAIR_GAP_S * 1e3:.0f} ms)")
    try:
        img = session.image(TOPIC_COLOR, index)[4]
        z16 = session.image(TOPIC_DEPTH, k)[4]
    except SessionError as exc:
        raise ValueError(f"{where}: {exc}") from None
    try:
        rgb = to_rgb(img, fmt)
    except cv2.error as exc:
        raise ValueError(f"{where}: colour frame {fn} ({fmt!r}, {img.shape}) does not convert: {exc}") from None
    di = intr["depth"]
    if (z16.shape[1], z16.shape[0]) != (di.width, di.height):
        raise ValueError(f"{where}: depth frames are {z16.shape[1]} × {z16.shape[0]}, the intrinsics' depth "
                         f"camera {di.width} × {di.height}")
    if "color" in intr_d:
        ci = intr["color"]
        if (rgb.shape[1], rgb.shape[0]) != (ci.width, ci.height):
            raise ValueError(f"{where}: colour frames are {rgb.shape[1]} × {rgb.shape[0]}, the intrinsics' colour "
                             f"camera {ci.width} × {ci.height}")
    else:
        # no colour camera in the file: the depth is taken as registered to the colour (e.g. aligned by
        # pyrealsense2 before recording), which needs equal frames
        ci = di
        if z16.shape != rgb.shape[:2]:
            raise ValueError(f"{where}: the intrinsics have no colour camera, and the depth {z16.shape} and colour "
                             f"{rgb.shape[:2]} frames differ in size: cannot register them")
        log.warning("%s: the intrinsics have no colour camera: the depth is taken as registered to the colour", where)
    rgb320, K320 = fit_colour(rgb, ci.matrix)
    d320 = align_depth(z16, intr, rgb320.shape[:2], K_color=K320).astype(np.float32) * float(intr["depth_scale"])

    try:
        arm = pose_track_from_session(session)
    except SessionError as exc:
        raise ValueError(f"{where}: the capture needs the arm's poses around the frame ({exc})") from None
    gap = float(np.min(np.abs(arm.time_s - t)))
    if gap > MAX_POSE_GAP_S:
        raise ValueError(f"{where}: the arm pose nearest colour frame {fn} is {gap * 1e3:.0f} ms away "
                         f"(at most {MAX_POSE_GAP_S * 1e3:.0f} ms): record the arm during the capture")
    near = np.abs(arm.time_s - t) <= STILL_WINDOW_S
    xyz, q = arm.at(np.array([t]))
    moved = float(np.ptp(arm.xyz_m[near], axis=0).max()) if near.sum() > 1 else 0.0
    turned = float(np.degrees(np.max((Rotation.from_quat(arm.quat_wxyz[near][:, [1, 2, 3, 0]])
                                      * Rotation.from_quat(q[0, [1, 2, 3, 0]]).inv()).magnitude()))) if near.any() else 0.0
    if moved > MAX_MOTION_M or turned > MAX_TURN_DEG:
        raise ValueError(f"{where}: the arm moved {moved * 1e3:.1f} mm and turned {turned:.2f}° within "
                         f"±{STILL_WINDOW_S * 1e3:.0f} ms of colour frame {fn} (at most {MAX_MOTION_M * 1e3:.0f} mm, "
                         f"{MAX_TURN_DEG}°): capture with the arm still")
    R_wc, pos = camera_pose(xyz[0], q[0], mount if mount is not None else session.config.camera)
    return Capture(rgb320, d320, K320, R_wc, pos, float(t), int(fn))
