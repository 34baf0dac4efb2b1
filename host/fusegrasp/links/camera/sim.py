"""``sim://?distance=0.4``: a simulated camera straight above a flat table (the emulator's camera)."""
from __future__ import annotations

import time

import numpy as np

from .backend import Backend
from .intrinsics import IDENTITY_EXTRINSICS, default_intrinsics
from .streams import format, stream

__all__ = ["SimBackend"]


class SimBackend(Backend):
    """A camera at ``distance`` m straight above a flat table: depth plane, grey colour, 30 fps."""
    name = "sim"

    def __init__(self, url, params, streams):
        super().__init__(url, params, streams)
        w, h, _, fps = streams.get(stream.depth, (848, 480, format.z16, 30))
        self.fps = fps
        d = default_intrinsics(w, h)
        self.intr = {"depth": d, "color": d, "depth_scale": 0.001,
                     "depth_to_color": IDENTITY_EXTRINSICS}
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
