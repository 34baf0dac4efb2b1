"""Wire format on the host side: the shared vectors (firmware/tests/vectors, also packed byte for byte by
the firmware's C tests), and the streaming decoder's resynchronisation after truncated, corrupt or
foreign bytes (docs/wire-format.md)."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from fusegrasp.config import default_config, derive
from fusegrasp.wire import (ALIGN, BLOCK_EXPONENT_MAX, MAGIC, PLATFORM_XWR6843, TLV_CRC, FrameDecoder, WireError,
                            block_exponent, decode_frame, decode_frames, encode_frame, seal_frame)

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "firmware" / "tests" / "vectors"
NAMES = ["basic", "max_gate", "small", "zeros"]


def read_vector(name: str) -> tuple[dict, bytes]:
    lines = (VECTORS / f"frame_{name}.txt").read_text().splitlines()
    meta, vals = {}, []
    for line in lines:
        key, *rest = line.split()
        try:
            vals.append(complex(float(key), float(rest[0])))
        except ValueError:
            meta[key] = [int(v) for v in rest]
    c, m = meta["shape"]
    meta["profiles"] = np.array(vals, np.complex64).reshape(c, m)
    return meta, (VECTORS / f"frame_{name}.bin").read_bytes()


def encode_vector(meta: dict) -> bytes:
    return encode_frame(meta["frame_number"][0], meta["frame_start_ticks"][0], meta["tick_rate_hz"][0],
                        meta["chirp_offsets"][1:], meta["first_bin"][0], meta["profiles"],
                        saturation_mask=meta["saturation_mask"][0])


@pytest.mark.parametrize("name", NAMES)
def test_vectors_encode_and_decode(name):
    meta, data = read_vector(name)
    assert encode_vector(meta) == data
    assert len(data) % ALIGN == 0 and data[:8] == MAGIC
    (frame,) = decode_frames(data)
    assert frame.frame_number == meta["frame_number"][0]
    assert frame.frame_start_ticks == meta["frame_start_ticks"][0]
    assert frame.time_cpu_cycles == meta["frame_start_ticks"][0] & 0xFFFFFFFF
    assert frame.tick_rate_hz == meta["tick_rate_hz"][0]
    assert frame.chirp_offsets_ticks == tuple(meta["chirp_offsets"][1:])
    assert frame.first_bin == meta["first_bin"][0] and frame.saturation_mask == meta["saturation_mask"][0]
    assert frame.packet_len == len(data)
    # quantisation: half an LSB of the block exponent
    lsb = 2.0 ** frame.block_exponent
    assert np.max(np.abs(frame.profiles.real - meta["profiles"].real), initial=0) <= 0.5 * lsb + 1e-6 * lsb
    assert np.max(np.abs(frame.profiles.imag - meta["profiles"].imag), initial=0) <= 0.5 * lsb + 1e-6 * lsb
    peak = max(np.max(np.abs(meta["profiles"].real)), np.max(np.abs(meta["profiles"].imag)))
    if peak:   # the exponent uses the int16 range: the peak lands in (16383, 32767]
        assert 16383 < peak / lsb <= 32767


def test_padding_and_sizes():
    meta, data = read_vector("basic")
    body = 40 + 8 + 8 + 8 * 16 * 4 + 8 + 16 + 8 + 8 + 4     # header, profiles, timing, CRC TLV
    assert len(data) == -(-body // 32) * 32 == derive(default_config()).frame_bytes
    assert data[body - 12:body - 4] == struct.pack("<2I", TLV_CRC, 4)
    assert struct.unpack_from("<I", data, body - 4)[0] == zlib.crc32(data[:body - 4] + data[body:])
    assert data[body:] == bytes(len(data) - body)
    _, big = read_vector("max_gate")
    # the largest gate the 80 % budget of a 921600-baud link carries at 100 fps
    assert derive(default_config().replace(gate={"num_bins": 19})).frame_bytes == len(big) <= 0.8 * 92160 / 100
    assert derive(default_config().replace(gate={"num_bins": 20})).frame_bytes > 0.8 * 92160 / 100
    assert derive(default_config()).max_gate_bins() == 19


def test_flipped_exponent_is_dropped_and_counted():
    """A corrupted block exponent passes every structural check: only the CRC stops it being imaged."""
    _, f = read_vector("basic")
    bad = bytearray(f)
    bad[40 + 8 + 5] = (bad[40 + 8 + 5] + 17) % 256   # the profiles TLV's i8 block exponent: values 2**17 x too high
    with pytest.raises(WireError, match=r"frame 42 at byte 0: CRC 0x[0-9A-F]{8} does not match"):
        decode_frame(bytes(bad))
    dec = FrameDecoder()
    frames = dec.feed(f + bytes(bad) + f)
    assert [fr.block_exponent for fr in frames] == [decode_frame(f).block_exponent] * 2
    assert dec.stats.frames == 2 and dec.stats.corrupt_frames == 1 and dec.stats.dropped_bytes == len(f)
    assert "CRC" in dec.stats.errors[-1]


def test_exponent_outside_the_encoders_range_is_refused_even_sealed():
    """An exponent the encoder never writes is refused on its own, CRC or not: past 112 the int16 values
    times 2**e are no longer finite float32."""
    _, f = read_vector("basic")
    for e in (BLOCK_EXPONENT_MAX + 1, 127):
        bad = bytearray(f)
        bad[40 + 8 + 5] = e
        with pytest.raises(WireError, match=rf"frame 42 at byte 0: block exponent {e} outside \[-128, 112\]"):
            decode_frame(seal_frame(bytes(bad)))
        dec = FrameDecoder()
        assert dec.feed(seal_frame(bytes(bad)) + f) and dec.stats.corrupt_frames == 1
    edge = bytearray(f)
    edge[40 + 8 + 5] = BLOCK_EXPONENT_MAX
    assert np.isfinite(decode_frame(seal_frame(bytes(edge))).profiles).all()
    # the encoder clamps there: a block near the float32 maximum saturates instead of decoding as inf
    huge = np.array([[3e38 + 0j, -3.4e38j, 1.0]], np.complex64)
    assert block_exponent(huge) == BLOCK_EXPONENT_MAX
    got = decode_frame(encode_frame(0, 0, 1, [], 1, huge)).profiles
    assert np.isfinite(got).all() and got[0, 0].real == np.float32(32767 * 2.0 ** 112)


def test_link_budget_table_in_the_docs_is_what_the_script_prints():
    import os
    import subprocess
    import sys
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "link_budget.py")], capture_output=True, text=True,
                         check=True, env=dict(os.environ, PYTHONPATH=str(ROOT / "host"))).stdout
    assert "| 921600 | 737 B | 19 | 736 B | 79.9 % |" in out
    assert out.strip() in (ROOT / "docs" / "wire-format.md").read_text()


def test_every_flipped_bit_is_refused():
    _, f = read_vector("max_gate")
    for k in range(len(f)):
        for bit in range(8):
            bad = bytearray(f)
            bad[k] ^= 1 << bit
            with pytest.raises(WireError):
                decode_frame(bytes(bad))


def test_frames_need_one_crc_tlv():
    _, f = read_vector("basic")
    crc_tlv = 40 + 528 + 32
    no_crc = bytearray(f)
    no_crc[crc_tlv:crc_tlv + 8] = struct.pack("<2I", 7, 4)    # the CRC TLV retyped as an unknown one
    with pytest.raises(WireError, match="0 CRC TLVs"):
        decode_frame(bytes(no_crc))
    two = bytearray(f)
    two[crc_tlv + 12:crc_tlv + 24] = struct.pack("<3I", TLV_CRC, 4, 0)    # a second CRC TLV in the padding
    two[32:36] = struct.pack("<I", 4)
    with pytest.raises(WireError, match="2 CRC TLVs"):
        decode_frame(bytes(two))
    # sealing recomputes the CRC of an edited frame (a tool editing it as the device would have sent it)
    edited = bytearray(f)
    edited[20:24] = struct.pack("<I", 43)
    with pytest.raises(WireError, match="CRC"):
        decode_frame(bytes(edited))
    assert decode_frame(seal_frame(bytes(edited))).frame_number == 43
    assert seal_frame(f) == f


def _stream(*parts: bytes) -> bytes:
    return b"".join(parts)


@pytest.mark.parametrize("chunk", [1, 7, 64, 10_000])
def test_stream_decoder_resyncs(chunk):
    _, f = read_vector("basic")
    _, g = read_vector("small")
    bad_platform = bytearray(f)
    bad_platform[16:20] = struct.pack("<I", 0x1642)
    bad_len = bytearray(f)
    bad_len[12:16] = struct.pack("<I", 600)          # not a multiple of 32
    bad_tlv = bytearray(f)
    bad_tlv[44:48] = struct.pack("<I", 9999)         # profiles TLV longer than the packet
    data = _stream(b"boot log line\r\n\x02\x01\x04", f, f[:100], g, bytes(bad_platform), f, bytes(bad_len), g,
                   bytes(bad_tlv), f, MAGIC[:5])
    dec, frames = FrameDecoder(), []
    for i in range(0, len(data), chunk):
        frames += dec.feed(data[i:i + chunk])
    assert [fr.frame_number for fr in frames] == [42, 1, 42, 1, 42]
    assert dec.stats.frames == 5
    assert dec.stats.corrupt_frames == 4             # the cut frame and the three corrupt ones
    assert dec.stats.dropped_bytes == 18 + 100 + 3 * len(f)
    assert dec.pending_bytes == 5                   # a magic word's start is kept for the next chunk
    assert any("cut short" in e for e in dec.stats.errors)
    assert any("platform" in e for e in dec.stats.errors)


def test_truncated_frame_waits_then_completes():
    _, f = read_vector("basic")
    dec = FrameDecoder()
    assert dec.feed(f[:-1]) == []
    assert dec.pending_bytes == len(f) - 1 and dec.stats.dropped_bytes == 0
    (frame,) = dec.feed(f[-1:])
    assert frame.frame_number == 42 and dec.pending_bytes == 0
    with pytest.raises(WireError, match="truncated frame"):
        decode_frame(f[:-1])
    with pytest.raises(WireError, match="truncated header"):
        decode_frame(f[:20])


def test_foreign_frames_and_unknown_tlvs():
    _, f = read_vector("basic")
    # a TI demo frame of another platform (xWR16xx) is skipped whole
    ti = bytearray(f)
    ti[16:20] = struct.pack("<I", 0xA1642)
    # a frame with an extra TLV type the host does not know is kept, the TLV handed over
    extra = struct.pack("<2I", 7, 8) + b"\x01" * 8
    frame = bytearray(f[:40]) + f[40:40 + 528 + 32] + extra + f[40 + 528 + 32:40 + 528 + 32 + 12]
    frame[32:36] = struct.pack("<I", 4)
    frame += bytes(-len(frame) % 32)
    frame[12:16] = struct.pack("<I", len(frame))
    dec = FrameDecoder()
    out = dec.feed(bytes(ti) + seal_frame(bytes(frame)) + b"\xff" * 300)
    assert len(out) == 1 and out[0].unknown_tlvs == [(7, b"\x01" * 8)]
    assert dec.stats.corrupt_frames == 1
    assert decode_frames(b"") == [] and decode_frames(b"\x00" * 100) == []


def test_random_bytes_never_raise():
    """A bounded random soak: noise, noise with magic words sprinkled in, flipped bits of real frames."""
    rng = np.random.default_rng(5)
    _, f = read_vector("basic")
    for trial in range(200):
        noise = bytearray(rng.integers(0, 256, int(rng.integers(1, 3000)), dtype=np.uint8).tobytes())
        for pos in rng.integers(0, len(noise), 3):
            noise[pos:pos] = MAGIC
        flipped = bytearray(f)
        for pos in rng.integers(0, len(f), int(rng.integers(1, 6))):
            flipped[pos] ^= 1 << int(rng.integers(0, 8))
        data = bytes(noise) + bytes(flipped) + f
        dec = FrameDecoder()
        frames = []
        for i in range(0, len(data), 97):
            frames += dec.feed(data[i:i + 97])
        assert frames and frames[-1].frame_number == 42        # the clean frame at the end always decodes
        assert dec.stats.dropped_bytes + dec.pending_bytes + sum(fr.packet_len for fr in frames) == len(data)


def test_platform_constant():
    assert PLATFORM_XWR6843 == 0x000A6843
