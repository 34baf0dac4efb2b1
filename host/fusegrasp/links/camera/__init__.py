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

Each backend is one module (:mod:`.v4l2`, :mod:`.replay`, :mod:`.sim`); :data:`BACKENDS` names them as
``"module:Class"`` and :func:`open_backend` imports one only when its scheme is used.

Errors are :mod:`fusegrasp.links.errors`: a missing node is ``DeviceNotFound`` (listing the video nodes
present), a stalled stream ``LinkTimeout`` naming the device and what to check.
"""
from __future__ import annotations

import importlib
import time
from urllib.parse import parse_qs, urlparse

from ..errors import DeviceNotFound, OpenFailed
from .align import align_depth
from .backend import Backend
from .intrinsics import Intrinsics, default_intrinsics, intrinsics_from_dict, load_intrinsics, save_intrinsics
from .streams import Frame, Frameset, format, stream

__all__ = ["stream", "format", "config", "pipeline", "align", "Intrinsics", "Frame", "Frameset", "BACKENDS",
           "open_backend", "load_intrinsics", "save_intrinsics", "intrinsics_from_dict", "default_intrinsics",
           "align_depth", "realsense_available"]

#: scheme -> "module:Class" (module relative to this package), imported when a URL of the scheme is opened;
#: ``realsense://`` is pyrealsense2 itself (same calls), so it has no backend here
BACKENDS = {"v4l2": ".v4l2:V4L2Backend", "replay": ".replay:ReplayBackend", "sim": ".sim:SimBackend",
            "realsense": "pyrealsense2"}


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


def realsense_available() -> bool:
    try:
        importlib.import_module("pyrealsense2")
        return True
    except ImportError:
        return False


def open_backend(url: str, streams: dict) -> Backend:
    """The backend for a device URL, its module imported now: the host's own (:data:`BACKENDS`) or one
    an installed package announces (``fusegrasp.camera_backends`` entry points, :mod:`fusegrasp.plugins`)."""
    from ...plugins import PluginMissing, camera_backend_names, load_camera_backend

    u = urlparse(url)
    if u.scheme in BACKENDS and ":" in BACKENDS[u.scheme]:
        module, _, name = BACKENDS[u.scheme].partition(":")
        cls = getattr(importlib.import_module(module, __name__), name)
    else:
        try:
            cls = load_camera_backend(u.scheme) if u.scheme not in BACKENDS else None
        except PluginMissing as exc:
            raise OpenFailed(f"camera {url}: {exc}") from None
        if cls is None:
            raise ValueError(f"unknown camera URL scheme {u.scheme!r} in {url!r}; valid: "
                             + ", ".join(f"{k}://" for k in [*BACKENDS, *camera_backend_names()]))
    return cls(u, parse_qs(u.query), streams)


class _Sensor:
    def __init__(self, scale: float):
        self._s = scale

    def get_depth_scale(self) -> float:
        return self._s


class _Device:
    def __init__(self, b: Backend):
        self.b = b

    def first_depth_sensor(self) -> _Sensor:
        return _Sensor(self.b.intr.get("depth_scale", 0.001))

    def get_info(self, _key=None) -> str:
        return f"{self.b.name}: {self.b.url.geturl()}"


class _Profile:
    def __init__(self, b: Backend):
        self.b = b

    def get_device(self) -> _Device:
        return _Device(self.b)

    def intrinsics(self, s: str) -> Intrinsics:
        return self.b.intr[s]


class pipeline:    # noqa: N801
    """``start(config)``, ``wait_for_frames(timeout_ms)``, ``stop()`` — as pyrealsense2's."""

    def __init__(self):
        self.b: Backend | None = None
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
        self.b = open_backend(url, streams)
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
