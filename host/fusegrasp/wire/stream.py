"""Streaming frame decoder: feed it bytes as they arrive; it resynchronises on the magic word.

Bytes before a magic word, a frame whose header or TLVs do not check out, and a frame cut short by a
later magic word are dropped and counted, never raised: a stream must survive a corrupt frame.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

from .format import HEADER, MAGIC, MAX_PACKET_LEN, Frame, WireError, decode_frame

log = logging.getLogger(__name__)


@dataclass
class DecoderStats:
    frames: int = 0
    dropped_bytes: int = 0      # bytes discarded while looking for a magic word or in bad frames
    corrupt_frames: int = 0     # candidate frames rejected by a header/TLV check
    errors: list[str] = field(default_factory=list)   # the last few rejection reasons


class FrameDecoder:
    """Incremental decoder. ``feed(chunk)`` returns the frames completed by that chunk."""

    def __init__(self, max_errors_kept: int = 20):
        self._buf = bytearray()
        self.stats = DecoderStats()
        self._max_errors = max_errors_kept

    def _drop(self, n: int) -> None:
        del self._buf[:n]
        self.stats.dropped_bytes += n

    def _reject(self, reason: str) -> None:
        self.stats.corrupt_frames += 1
        self.stats.errors = (self.stats.errors + [reason])[-self._max_errors:]
        log.debug("dropping candidate frame: %s", reason)
        self._drop(1)   # step past this magic word and search again

    def feed(self, chunk: bytes) -> list[Frame]:
        self._buf += chunk
        out: list[Frame] = []
        while True:
            idx = self._buf.find(MAGIC)
            if idx < 0:
                # keep a tail that may be the start of a magic word
                keep = len(MAGIC) - 1
                if len(self._buf) > keep:
                    self._drop(len(self._buf) - keep)
                return out
            if idx:
                self._drop(idx)
            if len(self._buf) < HEADER.size:
                return out
            total = int.from_bytes(self._buf[12:16], "little")
            if total < HEADER.size or total > MAX_PACKET_LEN:
                self._reject(f"totalPacketLen {total} out of range")
                continue
            # a magic word inside the claimed length means this frame was cut short: resync there
            nxt = self._buf.find(MAGIC, len(MAGIC), min(total, len(self._buf)))
            if nxt > 0:
                self._reject(f"frame cut short after {nxt} of {total} bytes by the next magic word")
                self._drop(nxt - 1)
                continue
            if len(self._buf) < total:
                return out
            try:
                frame = decode_frame(bytes(self._buf[:total]))
            except WireError as exc:
                self._reject(str(exc))
                continue
            del self._buf[:total]
            self.stats.frames += 1
            out.append(frame)

    @property
    def pending_bytes(self) -> int:
        return len(self._buf)


def decode_frames(data: bytes) -> list[Frame]:
    """Decode every frame in ``data`` (a capture of the data port), skipping corrupt or foreign bytes.

    Use :class:`FrameDecoder` to learn what was dropped.
    """
    dec = FrameDecoder()
    frames = dec.feed(data)
    return frames
