"""``v4l2:///dev/videoN?color=/dev/videoM&intrinsics=FILE.json``: the D435i's UVC nodes through OpenCV
(``CAP_V4L2``, Z16 read raw, colour YUYV converted). V4L2 cannot read the device's calibration, so the
intrinsics come from a stored file (:func:`~.intrinsics.save_intrinsics` writes one)."""
from __future__ import annotations

import glob
import importlib
import time
from pathlib import Path

import numpy as np

from ..errors import DeviceNotFound, LinkTimeout, OpenFailed
from .backend import Backend
from .intrinsics import load_intrinsics
from .streams import format, stream

__all__ = ["V4L2Backend", "video_nodes"]


def video_nodes() -> str:
    nodes = sorted(glob.glob("/dev/video*"))
    if not nodes:
        return "no /dev/video* nodes at all (is the camera on a USB 3 port? `dmesg | grep uvcvideo`)"
    names = []
    for n in nodes:
        try:
            names.append(f"{n} ({Path(f'/sys/class/video4linux/{Path(n).name}/name').read_text().strip()})")
        except OSError:
            names.append(n)
    return "video nodes present: " + ", ".join(names)


class V4L2Backend(Backend):
    """UVC nodes through OpenCV: depth as raw Z16 (16-bit little-endian), colour converted to RGB."""
    name = "v4l2"

    def __init__(self, url, params, streams, *, videocapture=None):
        super().__init__(url, params, streams)
        real = videocapture is None
        if real:
            import cv2

            videocapture = lambda path: cv2.VideoCapture(path, cv2.CAP_V4L2)  # noqa: E731
        self.cv2 = importlib.import_module("cv2")
        if "intrinsics" not in params:
            raise ValueError(f"camera {url.geturl()}: the V4L2 path needs ?intrinsics=FILE.json (V4L2 cannot read "
                             f"the D435i's calibration)")
        self.intr = load_intrinsics(params["intrinsics"][0])
        self.caps = {}
        nodes = {stream.depth: url.path or None, stream.color: params.get("color", [None])[0]}
        for s, (w, h, fmt, fps) in streams.items():
            node = nodes[s]
            if not node:
                raise ValueError(f"camera {url.geturl()}: no video node for the {s} stream (v4l2:///dev/videoN for "
                                 f"depth, ?color=/dev/videoM for colour)")
            if real and not Path(node).exists():
                raise DeviceNotFound(f"camera {s} node {node} does not exist; {video_nodes()}")
            cap = videocapture(node)
            if not cap.isOpened():
                raise OpenFailed(f"camera {s} node {node} could not be opened: check it exists ({video_nodes()}), "
                                 f"that you are in the 'video' group, and that no other program (realsense-viewer) "
                                 f"has it open")
            c = self.cv2
            cap.set(c.CAP_PROP_FRAME_WIDTH, w)
            cap.set(c.CAP_PROP_FRAME_HEIGHT, h)
            cap.set(c.CAP_PROP_FPS, fps)
            if s == stream.depth:
                cap.set(c.CAP_PROP_FOURCC, c.VideoWriter_fourcc(*"Z16 "))
                cap.set(c.CAP_PROP_CONVERT_RGB, 0)
            else:
                cap.set(c.CAP_PROP_FOURCC, c.VideoWriter_fourcc(*"YUYV"))
            self.caps[s] = (cap, node, w, h, fmt)

    def read(self, timeout_s):
        out = {}
        for s, (cap, node, w, h, fmt) in self.caps.items():
            deadline = time.monotonic() + timeout_s
            while True:
                ok, img = cap.read()
                if ok and img is not None:
                    break
                if time.monotonic() > deadline:
                    raise LinkTimeout(f"camera {s} node {node}: no frame within {timeout_s:.1f} s; check the USB 3 "
                                      f"cable and port (USB 2 cannot carry {w}x{h} depth), that the node is the "
                                      f"{s} one ({video_nodes()}), and that nothing else streams from it")
                time.sleep(0.005)
            # the driver's buffer time (uvcvideo: CLOCK_MONOTONIC at the frame's capture), in ms; OpenCV
            # answers 0 before the first frame and where the backend has none: then the receive time
            buffer_ms = float(cap.get(self.cv2.CAP_PROP_POS_MSEC) or 0.0)
            if s == stream.depth:
                raw = np.ascontiguousarray(img).view(np.uint8).ravel()
                if raw.size < w * h * 2:
                    raise OpenFailed(f"camera depth node {node} delivers {raw.size} B frames, not Z16 {w}x{h} "
                                     f"({w * h * 2} B): is it the depth node?")
                out[s] = (raw[:w * h * 2].view("<u2").reshape(h, w), format.z16, buffer_ms or None)
            else:
                rgb = img[..., ::-1] if fmt == format.rgb8 else img
                out[s] = (np.ascontiguousarray(rgb), fmt, buffer_ms or None)
        return out

    def close(self):
        for cap, *_ in self.caps.values():
            cap.release()
