"""The RGB-D camera behind a pyrealsense2-shaped API; V4L2 (OpenCV), replay and simulated sources.

    from fusegrasp.links import camera as rs          # the same calls as `import pyrealsense2 as rs`
    cfg = rs.config()
    cfg.enable_device("v4l2:///dev/video2?color=/dev/video4&intrinsics=d435i.json")  # or replay://s.mcap, sim://
    cfg.enable_stream(rs.stream.depth, 848, 480, rs.format.z16, 30)
    cfg.enable_stream(rs.stream.color, 848, 480, rs.format.rgb8, 30)
    pipe = rs.pipeline(); profile = pipe.start(cfg)
    scale = profile.get_device().first_depth_sensor().get_depth_scale()
    frames = rs.align(rs.stream.color).process(pipe.wait_for_frames())
    depth = np.asanyarray(frames.get_depth_frame().get_data())

Device URLs (a table maps scheme → backend, imported only when used):

* ``realsense://[SERIAL]`` — librealsense through ``pyrealsense2`` (when installed; it has the device's
  own calibration). :func:`pipeline` with no device picks it when ``pyrealsense2`` imports.
* ``v4l2:///dev/videoN?color=/dev/videoM&intrinsics=FILE.json`` — the D435i's UVC nodes through OpenCV
  (``CAP_V4L2``, Z16 read raw, colour YUYV converted); V4L2 cannot read the device's calibration, so the
  intrinsics come from a stored JSON file (``save_intrinsics`` writes one from pyrealsense2 or by hand).
* ``replay://PATH.mcap`` — the ``/camera/*`` topics of a session (docs/session-format.md).
* ``sim://?distance=0.4`` — a simulated camera looking straight down at a table (the emulator's camera).

Errors are :mod:`fusegrasp.links.errors`: a missing node is ``DeviceNotFound`` (listing the video nodes
present), a stalled stream ``LinkTimeout`` naming the device and what to check.
"""
from __future__ import annotations

import glob
import importlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np

from ..errors import DeviceNotFound, LinkIOError, LinkTimeout, OpenFailed

__all__ = ["stream", "format", "config", "pipeline", "align", "intrinsics", "Frame", "Frameset", "BACKENDS",
           "load_intrinsics", "save_intrinsics", "realsense_available"]


class stream:      # noqa: N801 (pyrealsense2's names)
    depth = "depth"
    color = "color"


class format:      # noqa: N801,A001
    z16 = "z16"
    rgb8 = "rgb8"
    bgr8 = "bgr8"
    yuyv = "yuyv"


@dataclass
class intrinsics:  # noqa: N801
    width: int
    height: int
    fx: float
    fy: float
    ppx: float
    ppy: float
    model: str = "brown_conrady"
    coeffs: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)

    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.ppx], [0, self.fy, self.ppy], [0, 0, 1.0]])


def load_intrinsics(path) -> dict:
    """{"depth": intrinsics, "color": intrinsics, "depth_scale": float, "depth_to_color": {rotation, translation}}."""
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DeviceNotFound(f"camera intrinsics file {path} does not exist: on the V4L2 path the D435i's "
                             f"calibration must come from a stored file (write one with save_intrinsics() on a "
                             f"machine with pyrealsense2, or from `rs-enumerate-devices -c`)") from None
    except ValueError as exc:
        raise ValueError(f"camera intrinsics file {path} is not JSON: {exc}") from None
    out = dict(d)
    for k in ("depth", "color"):
        if k in d:
            out[k] = intrinsics(**{**d[k], "coeffs": tuple(d[k].get("coeffs", (0,) * 5))})
    out.setdefault("depth_scale", 0.001)
    out.setdefault("depth_to_color", {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "translation": [0, 0, 0]})
    return out


def save_intrinsics(path, depth: intrinsics, color: intrinsics | None = None, *, depth_scale: float = 0.001,
                    rotation=None, translation=None) -> None:
    """Write the intrinsics file. ``rotation`` (depth → colour) is 9 values row-major, ``translation``
    metres; from pyrealsense2: ``np.reshape(extr.rotation, (3, 3)).T.ravel()`` and ``extr.translation``
    (its rotation is column-major)."""
    d = {"depth": depth.__dict__ | {"coeffs": list(depth.coeffs)}, "depth_scale": depth_scale,
         "depth_to_color": {"rotation": list(rotation or [1, 0, 0, 0, 1, 0, 0, 0, 1]),
                            "translation": list(translation or [0, 0, 0])}}
    if color is not None:
        d["color"] = color.__dict__ | {"coeffs": list(color.coeffs)}
    Path(path).write_text(json.dumps(d, indent=1))


def default_intrinsics(width: int = 848, height: int = 480, hfov_deg: float = 87.0) -> intrinsics:
    """A pinhole of the D435i's nominal depth field of view (87° horizontal) — for simulation only."""
    fx = width / 2 / np.tan(np.radians(hfov_deg) / 2)
    return intrinsics(width, height, fx, fx, width / 2 - 0.5, height / 2 - 0.5)


class Frame:
    def __init__(self, data: np.ndarray, number: int, timestamp_ms: float, kind: str, fmt: str, host_time_s: float):
        self._data, self._n, self._ts, self.kind, self.fmt, self.host_time_s = data, number, timestamp_ms, kind, fmt, host_time_s

    def get_data(self) -> np.ndarray:
        return self._data

    def get_width(self) -> int:
        return self._data.shape[1]

    def get_height(self) -> int:
        return self._data.shape[0]

    def get_frame_number(self) -> int:
        return self._n

    def get_timestamp(self) -> float:
        return self._ts

    def __bool__(self) -> bool:
        return self._data is not None

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self._data, dtype=dtype)


class Frameset:
    def __init__(self, frames: dict):
        self._f = frames

    def get_depth_frame(self) -> Frame | None:
        return self._f.get(stream.depth)

    def get_color_frame(self) -> Frame | None:
        return self._f.get(stream.color)

    def __iter__(self):
        return iter(self._f.values())


class config:      # noqa: N801
    def __init__(self):
        self.device: str | None = None
        self.streams: dict[str, tuple] = {}

    def enable_device(self, url: str) -> None:
        self.device = url

    def enable_stream(self, s: str, width: int = 848, height: int = 480, fmt: str | None = None, fps: int = 30) -> None:
        if s not in (stream.depth, stream.color):
            raise ValueError(f"stream must be stream.depth or stream.color, got {s!r}")
        self.streams[s] = (int(width), int(height), fmt or (format.z16 if s == stream.depth else format.rgb8), int(fps))


# ------------------------------------------------------------------------------------------ backends
class _Backend:
    name = "?"

    def __init__(self, url, params: dict, streams: dict):
        self.url, self.params, self.streams = url, params, streams
        self.intr: dict = {}

    def read(self, timeout_s: float) -> dict:
        """{stream: (array, format[, device time in ms or None])}: without a device time, the frame's
        timestamp is the time it was received."""
        raise NotImplementedError

    def close(self) -> None:
        pass


class _SimBackend(_Backend):
    """A camera at ``distance`` m straight above a flat table: depth plane, grey colour, 30 fps."""
    name = "sim"

    def __init__(self, url, params, streams):
        super().__init__(url, params, streams)
        w, h, _, fps = streams.get(stream.depth, (848, 480, format.z16, 30))
        self.fps = fps
        d = default_intrinsics(w, h)
        self.intr = {"depth": d, "color": d, "depth_scale": 0.001,
                     "depth_to_color": {"rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "translation": [0, 0, 0]}}
        self.distance = float(params.get("distance", ["0.4"])[0])
        self.n, self.t0 = 0, time.monotonic()

    def read(self, timeout_s):
        due = self.t0 + self.n / self.fps
        time.sleep(max(0.0, due - time.monotonic()))
        out = {}
        for s, (w, h, fmt, _) in self.streams.items():
            if s == stream.depth:
                out[s] = (np.full((h, w), round(self.distance / 0.001), np.uint16), fmt)
            else:
                out[s] = (np.full((h, w, 3), 128, np.uint8), fmt)
        self.n += 1
        return out


class _ReplayBackend(_Backend):
    name = "replay"

    def __init__(self, url, params, streams):
        super().__init__(url, params, streams)
        from ...session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, open_session

        path = url.path if url.netloc in ("", ".") else url.netloc + url.path
        s = open_session(path)
        intr = s.json(TOPIC_INTRINSICS)
        if intr is None:
            raise DeviceNotFound(f"camera replay {path}: the session has no {TOPIC_INTRINSICS} message")
        self.intr = load_intrinsics_dict(intr)
        # headers now, pixels frame by frame as they are replayed: a long recording stays on disk
        self.depth_t = [h[1] for h in s.image_headers(TOPIC_DEPTH)] if TOPIC_DEPTH in s.topics else []
        self.color_t = [h[1] for h in s.image_headers(TOPIC_COLOR)] if TOPIC_COLOR in s.topics else []
        self._depth = s.images(TOPIC_DEPTH) if self.depth_t else iter(())
        self._color = s.images(TOPIC_COLOR) if self.color_t else iter(())
        self.i = 0
        self.realtime = params.get("realtime", ["1"])[0] != "0"
        self.t0 = None

    def read(self, timeout_s):
        n = max(len(self.depth_t), len(self.color_t))
        if self.i >= n:
            raise LinkTimeout(f"camera replay {self.url.geturl()}: end of recording after {n} frames")
        times = self.depth_t or self.color_t
        if self.realtime:
            if self.t0 is None:
                self.t0 = time.monotonic() - times[0]
            time.sleep(max(0.0, self.t0 + times[self.i] - time.monotonic()))
        out = {}
        try:
            if self.i < len(self.depth_t):
                out[stream.depth] = (next(self._depth)[4], format.z16)
            if self.i < len(self.color_t):
                _, _, _, fmt, img = next(self._color)
                out[stream.color] = (img, fmt.decode().strip().lower())
        except (ValueError, StopIteration) as exc:      # SessionError is a ValueError
            raise LinkIOError(f"camera replay {self.url.geturl()}: frame {self.i} unreadable: "
                              f"{exc or 'the recording ended early'}") from exc
        self.i += 1
        return out

    def close(self) -> None:
        for it in (self._depth, self._color):
            close = getattr(it, "close", None)
            if close:
                close()


def load_intrinsics_dict(d: dict) -> dict:
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(d, fh)
    try:
        return load_intrinsics(fh.name)
    finally:
        Path(fh.name).unlink()


def _video_nodes() -> str:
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


class _V4L2Backend(_Backend):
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
                raise DeviceNotFound(f"camera {s} node {node} does not exist; {_video_nodes()}")
            cap = videocapture(node)
            if not cap.isOpened():
                raise OpenFailed(f"camera {s} node {node} could not be opened: check it exists ({_video_nodes()}), "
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
                                      f"{s} one ({_video_nodes()}), and that nothing else streams from it")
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


#: scheme -> "module:class" (module relative to this package, or a top-level one), imported lazily
BACKENDS = {"v4l2": "._V4L2Backend", "replay": "._ReplayBackend", "sim": "._SimBackend", "realsense": "pyrealsense2"}


def realsense_available() -> bool:
    try:
        importlib.import_module("pyrealsense2")
        return True
    except ImportError:
        return False


def _backend(url: str, streams: dict) -> _Backend:
    u = urlparse(url)
    if u.scheme not in BACKENDS:
        raise ValueError(f"unknown camera URL scheme {u.scheme!r} in {url!r}; valid: "
                         + ", ".join(f"{k}://" for k in BACKENDS))
    cls = globals()[BACKENDS[u.scheme][1:]]
    return cls(u, parse_qs(u.query), streams)


class _Sensor:
    def __init__(self, scale: float):
        self._s = scale

    def get_depth_scale(self) -> float:
        return self._s


class _Device:
    def __init__(self, b: _Backend):
        self.b = b

    def first_depth_sensor(self) -> _Sensor:
        return _Sensor(self.b.intr.get("depth_scale", 0.001))

    def get_info(self, _key=None) -> str:
        return f"{self.b.name}: {self.b.url.geturl()}"


class _Profile:
    def __init__(self, b: _Backend):
        self.b = b

    def get_device(self) -> _Device:
        return _Device(self.b)

    def intrinsics(self, s: str) -> intrinsics:
        return self.b.intr[s]


class pipeline:    # noqa: N801
    """``start(config)``, ``wait_for_frames(timeout_ms)``, ``stop()`` — as pyrealsense2's."""

    def __init__(self):
        self.b: _Backend | None = None
        self.n = 0

    def start(self, cfg: config | None = None) -> _Profile:
        cfg = cfg or config()
        url = cfg.device
        if url is None or url.startswith("realsense://"):
            if not realsense_available():
                raise DeviceNotFound("no camera device given and pyrealsense2 is not installed: name one with "
                                     "config.enable_device('v4l2:///dev/videoN?color=...&intrinsics=...'), "
                                     "'replay://session.mcap' or 'sim://'")
            raise OpenFailed("pyrealsense2 is installed: use `pyrealsense2.pipeline` directly (same calls)")
        streams = cfg.streams or {stream.depth: (848, 480, format.z16, 30), stream.color: (848, 480, format.rgb8, 30)}
        self.b = _backend(url, streams)
        return _Profile(self.b)

    def get_active_profile(self) -> _Profile:
        return _Profile(self.b)

    def wait_for_frames(self, timeout_ms: int = 5000) -> Frameset:
        if self.b is None:
            raise RuntimeError("pipeline.wait_for_frames() before start()")
        got = self.b.read(timeout_ms / 1000.0)
        t = time.monotonic()
        self.n += 1
        frames = {}
        for s, (a, f, *device_ms) in got.items():
            ms = device_ms[0] if device_ms and device_ms[0] is not None else t * 1e3
            frames[s] = Frame(a, self.n, ms, s, f, t)
        return Frameset(frames)

    def stop(self) -> None:
        if self.b is not None:
            self.b.close()
            self.b = None


class align:       # noqa: N801
    """Depth reprojected into the colour camera's pixels (pinhole, no distortion) — ``rs.align``."""

    def __init__(self, to: str = stream.color):
        if to != stream.color:
            raise ValueError("only alignment to the colour stream is implemented")
        self.to = to
        self.intr: dict | None = None

    def process(self, fs: Frameset, intr: dict | None = None) -> Frameset:
        d, c = fs.get_depth_frame(), fs.get_color_frame()
        intr = intr or self.intr
        if d is None or c is None or intr is None:
            return fs
        return Frameset({stream.depth: Frame(align_depth(d.get_data(), intr, c.get_data().shape[:2]), d.get_frame_number(),
                                             d.get_timestamp(), stream.depth, d.fmt, d.host_time_s),
                         stream.color: c})


def align_depth(depth: np.ndarray, intr: dict, color_hw: tuple[int, int], K_color=None) -> np.ndarray:
    """Z16 depth image → the colour camera's (H, W) grid; nearest depth wins where pixels collide.

    Each depth pixel fills the colour pixels its footprint covers (its centre projected, ± half its size
    scaled by the focal-length and depth ratio, as ``rs.align`` projects a pixel's corners), so a colour
    grid finer than the depth one (the D435's colour camera at its own resolution) has no holes between
    the landings. ``K_color``: the 3 × 3 intrinsics of the (H, W) grid to project into (e.g. the colour
    camera cropped and scaled to the networks' 320 × 240) instead of ``intr["color"]``.
    ``depth_to_color.rotation`` is row-major (pyrealsense2's ``extrinsics.rotation`` is column-major:
    transpose it when writing the file)."""
    di = intr["depth"]
    if K_color is None:
        ci = intr.get("color", intr["depth"])
        K_color = np.array([[ci.fx, 0, ci.ppx], [0, ci.fy, ci.ppy], [0, 0, 1.0]])
    K_color = np.asarray(K_color, float)
    scale = intr.get("depth_scale", 0.001)
    R = np.asarray(intr["depth_to_color"]["rotation"], float).reshape(3, 3)
    T = np.asarray(intr["depth_to_color"]["translation"], float)
    v, u = np.nonzero(depth)
    z = depth[v, u].astype(float) * scale
    pts = np.stack([(u - di.ppx) / di.fx * z, (v - di.ppy) / di.fy * z, z], axis=1) @ R.T + T
    ok = pts[:, 2] > 0
    pts, z, zc = pts[ok], z[ok], pts[ok, 2]
    uf = pts[:, 0] / zc * K_color[0, 0] + K_color[0, 2]
    vf = pts[:, 1] / zc * K_color[1, 1] + K_color[1, 2]
    # the colour pixels (integer centres) inside the footprint [c − h, c + h); a footprint under one
    # pixel fills the pixel its centre is in
    def span(c, h):
        lo, hi = np.ceil(c - h).astype(int), np.ceil(c + h).astype(int) - 1
        small = (hi < lo) | (2 * h < 1)
        r = np.round(c).astype(int)
        return np.where(small, r, lo), np.where(small, r, hi)

    u_lo, u_hi = span(uf, 0.5 * K_color[0, 0] / di.fx * z / zc)
    v_lo, v_hi = span(vf, 0.5 * K_color[1, 1] / di.fy * z / zc)
    H, W = color_hw
    out = np.full((H, W), np.iinfo(np.uint16).max, np.uint16)
    zz = np.clip(np.round(zc / scale), 1, 65534).astype(np.uint16)
    span_u, span_v = (int((u_hi - u_lo).max()) + 1, int((v_hi - v_lo).max()) + 1) if zz.size else (0, 0)
    for dv in range(span_v):
        for du in range(span_u):
            uc, vc = u_lo + du, v_lo + dv
            m = (uc <= u_hi) & (vc <= v_hi) & (uc >= 0) & (uc < W) & (vc >= 0) & (vc < H)
            np.minimum.at(out, (vc[m], uc[m]), zz[m])
    out[out == np.iinfo(np.uint16).max] = 0
    return out
