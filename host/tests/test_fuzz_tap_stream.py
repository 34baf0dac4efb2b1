"""The data tap's stream splitter on arbitrary device output: frames, ackPings and garbage (magic
fragments and bogus lengths included), cut into reads anywhere. Every byte comes out once, in order,
and every piece it calls a frame is one; it never raises (it has no error to raise)."""
from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fusegrasp.wire import MAGIC, decode_frame, encode_frame
from fusegrasp.emulate.tap import split_stream

FRAME = encode_frame(7, 123456, 200_000_000, [0, 1000], 4, np.ones((8, 3), complex))

pieces = st.one_of(
    st.just(FRAME),
    st.just(b"\xff" * 16),                                      # ackPing
    st.binary(max_size=40),
    st.builds(lambda k, tail: MAGIC[:k] + tail, st.integers(1, len(MAGIC)), st.binary(max_size=12)),
)


@given(st.lists(pieces, max_size=8), st.lists(st.integers(0, 400), max_size=6))
def test_every_byte_passes_once_in_order(parts, cuts):
    stream = b"".join(parts)
    bounds = sorted({0, len(stream), *(c for c in cuts if c < len(stream))})
    buf, out = bytearray(), []
    for a, b in zip(bounds, bounds[1:]):
        buf += stream[a:b]
        out += split_stream(buf)
    out += split_stream(buf, final=True)
    assert b"".join(d for d, _ in out) == stream and not buf
    for data, is_frame in out:
        if is_frame:
            assert data[:8] == MAGIC and int.from_bytes(data[12:16], "little") == len(data)
    if parts == [FRAME]:
        assert out == [(FRAME, True)] and decode_frame(out[0][0]).frame_number == 7
