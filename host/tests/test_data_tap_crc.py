"""The emulator's data tap against the CRC-checked wire format (docs/wire-format.md, docs/hil.md §3): a
frame whose profile bytes the tap flips is dropped and counted by the host's decoder, never imaged, and a
clock jump the tap applies yields frames that still check out (their CRC recomputed, as a device whose
clock jumped would send them)."""
from __future__ import annotations

import numpy as np

from fusegrasp.wire import FrameDecoder, decode_frame, encode_frame
from fusegrasp.emulate.tap import DataTap, Faults, patch_ticks


def _frames(n: int) -> list[bytes]:
    rng = np.random.default_rng(5)
    return [encode_frame(k, 2_000_000 * k, 200_000_000, [0, 13_800], 4,
                         (rng.standard_normal((8, 16)) + 1j * rng.standard_normal((8, 16))) * 3000)
            for k in range(n)]


def _through_tap(faults: Faults, frames: list[bytes]) -> list[bytes]:
    """The frames as the tap schedules them for the line (caught as they are queued: its sender thread
    would otherwise take them off the queue as their time comes)."""
    tap = DataTap(None, baud=921600, faults=faults)
    sent: list[bytes] = []
    tap._queue = lambda _t, kind, item: sent.append(item) if kind == "frame" else None
    try:
        for w in frames:
            tap.offer(w, 0.0)
        return sent
    finally:
        tap.close()


def test_flipped_payload_bytes_are_dropped_and_counted():
    frames = _frames(5)
    out = _through_tap(Faults(corrupt_payload={2: 4}, seed=2), frames)
    assert out[2] != frames[2] and len(out[2]) == len(frames[2])
    dec = FrameDecoder()
    got = dec.feed(b"".join(out))
    assert [f.frame_number for f in got] == [0, 1, 3, 4]
    assert dec.stats.corrupt_frames == 1 and dec.stats.dropped_bytes == len(frames[2])
    assert "CRC" in dec.stats.errors[-1]


def test_clock_jump_frames_are_resealed():
    frames = _frames(4)
    out = _through_tap(Faults(clock_jump={1: 2_000_000}), frames)
    ticks = [decode_frame(w).frame_start_ticks for w in out]
    assert ticks == [0, 4_000_000, 6_000_000, 8_000_000]
    w = patch_ticks(frames[0], 123)
    assert decode_frame(w).frame_start_ticks == 123 and decode_frame(w).time_cpu_cycles == 123
