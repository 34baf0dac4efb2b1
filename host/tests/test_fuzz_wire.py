"""Property-based tests of the wire decoders (docs/wire-format.md): on any bytes ``decode_frame`` returns a
frame or raises :class:`WireError` and nothing else; the streaming :class:`FrameDecoder` never raises,
accounts for every byte it was fed, holds no more than one frame's worth of bytes, and drops and counts
a frame any of whose bytes were changed, whatever the chunking."""
from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fusegrasp.wire import MAGIC, FrameDecoder, WireError, decode_frame, decode_frames, encode_frame
from fusegrasp.wire.format import MAX_PACKET_LEN


@st.composite
def frames(draw, frame_number=st.integers(0, 2 ** 32 - 1)):
    """A frame as the firmware packs it: any gate of 1-19 bins, any finite float32 values."""
    nch, nb = draw(st.sampled_from([1, 4, 8])), draw(st.integers(1, 19))
    scale = 2.0 ** draw(st.integers(-40, 60))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    p = ((rng.standard_normal((nch, nb)) + 1j * rng.standard_normal((nch, nb))) * scale).astype(np.complex64)
    offsets = draw(st.lists(st.integers(0, 2 ** 32 - 1), max_size=4))
    return encode_frame(draw(frame_number), draw(st.integers(0, 2 ** 64 - 1)), draw(st.integers(1, 2 ** 32 - 1)),
                        offsets, draw(st.integers(0, 0xFFFF)), p, saturation_mask=draw(st.integers(0, 255)))


@st.composite
def corrupted(draw, frame: bytes) -> bytes:
    """``frame`` with 1-8 of its bytes changed (each to a different value)."""
    bad = bytearray(frame)
    for pos in draw(st.lists(st.integers(0, len(frame) - 1), min_size=1, max_size=8, unique=True)):
        bad[pos] ^= draw(st.integers(1, 255))
    return bytes(bad)


def _feed(data: bytes, cuts: list[int]) -> tuple[FrameDecoder, list]:
    dec, out, prev = FrameDecoder(), [], 0
    for cut in sorted(c % (len(data) + 1) for c in cuts) + [len(data)]:
        out += dec.feed(data[prev:cut])
        prev = max(prev, cut)
    return dec, out


def _check_accounting(dec: FrameDecoder, out: list, data: bytes) -> None:
    assert dec.stats.dropped_bytes + dec.pending_bytes + sum(f.packet_len for f in out) == len(data)
    assert dec.pending_bytes <= MAX_PACKET_LEN
    assert dec.stats.frames == len(out)


noise = st.binary(max_size=3000)
# noise with magic words and pieces of real frames spliced in, so the decoder gets past its first checks
spliced = st.lists(st.one_of(st.binary(max_size=200), st.just(MAGIC), frames().map(lambda f: f[:len(f) // 2]),
                             frames()), max_size=6).map(b"".join)


@given(st.one_of(noise, spliced))
def test_decode_frame_returns_or_raises_wire_error(data):
    try:
        frame = decode_frame(data)
    except WireError as exc:
        assert str(exc)
    else:
        assert frame.packet_len <= len(data) and np.all(np.isfinite(frame.profiles))


@given(st.one_of(noise, spliced), st.lists(st.integers(0, 10_000), max_size=8))
def test_stream_never_raises_and_accounts_for_every_byte(data, cuts):
    dec, out = _feed(data, cuts)
    _check_accounting(dec, out, data)
    # the chunking changes nothing: the same frames as from the whole capture at once
    assert [(f.frame_number, f.packet_len) for f in out] == [(f.frame_number, f.packet_len) for f in decode_frames(data)]


@given(st.data(), st.lists(st.integers(0, 10_000), max_size=8))
def test_corrupted_frame_is_dropped_and_counted(data, cuts):
    good_a = data.draw(frames(frame_number=st.just(1)))
    bad = data.draw(corrupted(data.draw(frames(frame_number=st.just(2)))))
    good_b = data.draw(frames(frame_number=st.just(3)))
    with_error = None
    try:
        decode_frame(bad)
    except WireError as exc:
        with_error = str(exc)
    assert with_error, "a frame with changed bytes decoded"
    stream = good_a + bad + good_b
    dec, out = _feed(stream, cuts)
    assert [f.frame_number for f in out] == [1, 3]
    assert dec.stats.dropped_bytes == len(bad)
    if bad[:len(MAGIC)] == MAGIC:   # a candidate frame, rejected (else its bytes were garbage before a magic word)
        assert dec.stats.corrupt_frames >= 1 and dec.stats.errors
    _check_accounting(dec, out, stream)
