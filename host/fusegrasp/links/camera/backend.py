"""What every camera backend provides: frames per stream with their intrinsics."""
from __future__ import annotations

__all__ = ["Backend"]


class Backend:
    name = "?"

    # url: the parsed device URL; params: its query (parse_qs); streams: {stream: (w, h, format, fps)}

    def __init__(self, url, params: dict, streams: dict):
        self.url, self.params, self.streams = url, params, streams
        self.intr: dict = {}

    def read(self, timeout_s: float) -> dict:
        """{stream: (array, format[, device time in ms or None])}: without a device time, the frame's
        timestamp is the time it was received."""
        raise NotImplementedError

    def close(self) -> None:
        pass
