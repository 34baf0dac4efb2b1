"""Stream names, formats and the frames a pipeline returns, with pyrealsense2's names and calls."""
from __future__ import annotations

import numpy as np

__all__ = ["stream", "format", "Frame", "Frameset"]


class stream:      # noqa: N801 (pyrealsense2's names)
    depth = "depth"
    color = "color"


class format:      # noqa: N801,A001
    z16 = "z16"
    rgb8 = "rgb8"
    bgr8 = "bgr8"
    yuyv = "yuyv"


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
