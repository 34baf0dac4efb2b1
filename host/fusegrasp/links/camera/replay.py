"""``replay://PATH.mcap``: the ``/camera/*`` topics of a recorded session (docs/session-format.md)."""
from __future__ import annotations

import time

from ...session import TOPIC_COLOR, TOPIC_DEPTH, TOPIC_INTRINSICS, open_session
from ..errors import DeviceNotFound, LinkIOError, LinkTimeout
from .backend import Backend
from .intrinsics import intrinsics_from_dict
from .streams import format, stream

__all__ = ["ReplayBackend"]


class ReplayBackend(Backend):
    name = "replay"

    def __init__(self, url, params, streams):
        super().__init__(url, params, streams)
        path = url.path if url.netloc in ("", ".") else url.netloc + url.path
        s = open_session(path)
        intr = s.json(TOPIC_INTRINSICS)
        if intr is None:
            raise DeviceNotFound(f"camera replay {path}: the session has no {TOPIC_INTRINSICS} message")
        try:
            self.intr = intrinsics_from_dict(intr)
        except ValueError as exc:
            raise LinkIOError(f"camera replay {path}: {TOPIC_INTRINSICS}: {exc}") from None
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
