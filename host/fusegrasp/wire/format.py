"""The radar data-port frame format (docs/wire-format.md is the byte-by-byte reference).

A frame is the TI out-of-box demo header (40 B, little-endian) followed by TLVs and zero padding to
a multiple of 32 bytes. Project TLVs:

* ``TLV_GATED_PROFILES`` (2001): u16 first_bin, u16 num_bins, u8 num_channels, i8 block_exponent,
  u8 saturation_mask, u8 flags, then num_channels × num_bins × (int16 re, int16 im), channel-major;
  value = (re + j·im) · 2**block_exponent.
* ``TLV_TIMING`` (2002): u64 frame_start_ticks, u32 tick_rate_hz, u16 num_chirps, u16 reserved,
  then num_chirps × u32 chirp start offsets (ticks after frame start).
* ``TLV_CRC`` (2003): u32 CRC-32 (zlib's) of every byte of the packet except these 4, padding included.
  The last TLV the firmware writes; a frame without exactly one, or whose CRC does not match, is refused.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

MAGIC = bytes([0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07])
PLATFORM_XWR6843 = 0x000A6843
#: firmware version in the header: major << 24 | minor << 16 | patch << 8 | build
FIRMWARE_VERSION = 0x00010000
HEADER = struct.Struct("<8s8I")          # magic, version, totalPacketLen, platform, frameNumber,
                                         # timeCpuCycles, numDetectedObj, numTLVs, subFrameNumber
TLV_HEADER = struct.Struct("<2I")        # type, payload length (bytes, without this header)
PROFILES_HEADER = struct.Struct("<HHBbBB")
TIMING_HEADER = struct.Struct("<QIHH")
ALIGN = 32

TLV_GATED_PROFILES = 2001
TLV_TIMING = 2002
TLV_CRC = 2003
CRC_BYTES = 4

#: decoder sanity bounds (a frame of 8 ch × 64 bins is 2.2 kB; anything far above is corruption)
MAX_PACKET_LEN = 65536
MAX_TLVS = 32

INT16_MAX = 32767
#: block exponent range: the i8 floor, and the largest e for which every int16 value times 2**e is a finite
#: float32 (32768 · 2**112 = 2**127). The encoder clamps to it (a block above 32767 · 2**112 ≈ 1.7e38
#: saturates), the decoders refuse anything outside it.
BLOCK_EXPONENT_MIN = -128
BLOCK_EXPONENT_MAX = 112


class WireError(ValueError):
    """A frame that cannot be decoded; the message says which field and where (byte offset)."""


@dataclass
class Frame:
    """One decoded data-port frame. ``profiles`` is complex (num_channels, num_bins), channel order
    TX1: RX0–3, TX3: RX0–3, already scaled by ``2**block_exponent``."""
    frame_number: int
    time_cpu_cycles: int
    first_bin: int
    profiles: np.ndarray
    block_exponent: int = 0
    saturation_mask: int = 0
    frame_start_ticks: int | None = None
    tick_rate_hz: int | None = None
    chirp_offsets_ticks: tuple[int, ...] = ()
    version: int = FIRMWARE_VERSION
    subframe_number: int = 0
    packet_len: int = 0
    unknown_tlvs: list[tuple[int, bytes]] = field(default_factory=list)

    @property
    def num_bins(self) -> int:
        return self.profiles.shape[1]

    @property
    def device_time_s(self) -> float | None:
        if self.frame_start_ticks is None or not self.tick_rate_hz:
            return None
        return self.frame_start_ticks / self.tick_rate_hz


def _round_half_away(v: np.ndarray) -> np.ndarray:
    return np.sign(v) * np.floor(np.abs(v) + 0.5)


def block_exponent(values: np.ndarray) -> int:
    """Smallest e with max(|re|, |im|) · 2**-e ≤ 32767 (0 for an all-zero block), clamped to
    [BLOCK_EXPONENT_MIN, BLOCK_EXPONENT_MAX]."""
    peak = float(max(np.max(np.abs(values.real), initial=0.0), np.max(np.abs(values.imag), initial=0.0)))
    if peak == 0.0:
        return 0
    e = int(np.ceil(np.log2(peak / INT16_MAX)))
    # ceil(log2) can land one short when peak/32767 is an exact power of two after rounding
    while _round_half_away(np.array(peak * 2.0 ** -e)) > INT16_MAX:
        e += 1
    return int(np.clip(e, BLOCK_EXPONENT_MIN, BLOCK_EXPONENT_MAX))


def quantise_profiles(profiles: np.ndarray) -> tuple[np.ndarray, int]:
    """Complex (C, M) → (int16 (C, M, 2) re/im, block exponent), rounding half away from zero."""
    profiles = np.asarray(profiles)
    e = block_exponent(profiles)
    scale = 2.0 ** -e
    q = np.stack([_round_half_away(profiles.real * scale), _round_half_away(profiles.imag * scale)], axis=-1)
    return np.clip(q, -32768, INT16_MAX).astype("<i2"), e


def encode_frame(frame_number: int, frame_start_ticks: int, tick_rate_hz: int,
                 chirp_offsets_ticks, first_bin: int, profiles: np.ndarray, *,
                 saturation_mask: int = 0, subframe_number: int = 0) -> bytes:
    """Pack one frame exactly as the firmware does (same bytes; see firmware/core/tlv.c).

    ``profiles`` complex (num_channels, num_bins) in the channel order above; it is quantised to
    int16 with a per-frame block exponent.
    """
    profiles = np.asarray(profiles)
    if profiles.ndim != 2:
        raise ValueError(f"profiles must be (num_channels, num_bins), got shape {profiles.shape}")
    q, e = quantise_profiles(profiles)
    nch, nb = profiles.shape
    prof = TLV_HEADER.pack(TLV_GATED_PROFILES, PROFILES_HEADER.size + q.nbytes) + \
        PROFILES_HEADER.pack(first_bin, nb, nch, e, saturation_mask & 0xFF, 0) + q.tobytes()
    offsets = [int(o) for o in chirp_offsets_ticks]
    timing = TLV_HEADER.pack(TLV_TIMING, TIMING_HEADER.size + 4 * len(offsets)) + \
        TIMING_HEADER.pack(int(frame_start_ticks) & (2 ** 64 - 1), int(tick_rate_hz), len(offsets), 0) + \
        struct.pack(f"<{len(offsets)}I", *offsets)
    crc_tlv = TLV_HEADER.pack(TLV_CRC, CRC_BYTES)
    body_len = HEADER.size + len(prof) + len(timing) + len(crc_tlv) + CRC_BYTES
    total = -(-body_len // ALIGN) * ALIGN
    header = HEADER.pack(MAGIC, FIRMWARE_VERSION, total, PLATFORM_XWR6843, frame_number & 0xFFFFFFFF,
                         int(frame_start_ticks) & 0xFFFFFFFF, 0, 3, subframe_number)
    head = header + prof + timing + crc_tlv
    tail = bytes(total - body_len)
    return head + struct.pack("<I", zlib.crc32(tail, zlib.crc32(head))) + tail


def frame_crc(buf: bytes | memoryview, offset: int, total: int, value_at: int) -> int:
    """CRC-32 of the packet ``buf[offset:offset + total]`` except its 4 CRC value bytes at ``buf[value_at]``."""
    mv = memoryview(buf)
    return zlib.crc32(mv[value_at + CRC_BYTES:offset + total], zlib.crc32(mv[offset:value_at]))


def _tlvs(mv: memoryview, offset: int, total: int, ntlv: int, fnum: int):
    """(index, type, payload start, payload length) of each TLV, checking that it lies inside the packet."""
    pos, end = offset + HEADER.size, offset + total
    for i in range(ntlv):
        if pos + TLV_HEADER.size > end:
            raise WireError(f"frame {fnum} at byte {offset}: TLV {i} header runs past the packet end")
        ttype, tlen = TLV_HEADER.unpack_from(mv, pos)
        pos += TLV_HEADER.size
        if pos + tlen > end:
            raise WireError(f"frame {fnum} at byte {offset}: TLV {i} (type {ttype}) length {tlen} runs past the packet end")
        yield i, ttype, pos, tlen
        pos += tlen


def _crc_value_at(mv: memoryview, offset: int, total: int, ntlv: int, fnum: int) -> int:
    """Where the single CRC TLV's value lies (a WireError unless there is exactly one, 4 bytes long)."""
    found = [(pos, tlen) for _i, ttype, pos, tlen in _tlvs(mv, offset, total, ntlv, fnum) if ttype == TLV_CRC]
    if len(found) != 1:
        raise WireError(f"frame {fnum} at byte {offset}: {len(found)} CRC TLVs ({TLV_CRC}), need exactly 1")
    pos, tlen = found[0]
    if tlen != CRC_BYTES:
        raise WireError(f"frame {fnum} at byte {offset}: CRC TLV of {tlen} bytes, need {CRC_BYTES}")
    return pos


def seal_frame(frame: bytes) -> bytes:
    """``frame`` (one whole packet, its CRC TLV in place) with its CRC recomputed: for tools that edit a
    frame as the device would have sent it. Raises :class:`WireError` when the packet's layout is broken."""
    mv = memoryview(frame)
    if len(mv) < HEADER.size or bytes(mv[:len(MAGIC)]) != MAGIC:
        raise WireError(f"cannot seal {len(mv)} bytes: not a frame (no header or magic word at byte 0)")
    _magic, _version, total, _platform, fnum, _cycles, _ndet, ntlv, _sub = HEADER.unpack_from(mv, 0)
    if total != len(mv) or ntlv > MAX_TLVS:
        raise WireError(f"cannot seal frame {fnum}: totalPacketLen {total} and numTLVs {ntlv} for a "
                        f"{len(mv)}-byte packet (need totalPacketLen {len(mv)}, numTLVs <= {MAX_TLVS})")
    at = _crc_value_at(mv, 0, total, ntlv, fnum)
    out = bytearray(frame)
    struct.pack_into("<I", out, at, frame_crc(mv, 0, total, at))
    return bytes(out)


def decode_frame(buf: bytes | memoryview, offset: int = 0) -> Frame:
    """Decode the frame starting at ``buf[offset]``; raise :class:`WireError` naming the bad field."""
    mv = memoryview(buf)
    if len(mv) - offset < HEADER.size:
        raise WireError(f"truncated header at byte {offset}: {len(mv) - offset} of {HEADER.size} bytes")
    magic, version, total, platform, fnum, cycles, _ndet, ntlv, subframe = HEADER.unpack_from(mv, offset)
    if magic != MAGIC:
        raise WireError(f"no magic word at byte {offset}")
    if total < HEADER.size or total > MAX_PACKET_LEN or total % ALIGN:
        raise WireError(f"frame at byte {offset}: totalPacketLen {total} is not a multiple of {ALIGN} in "
                        f"[{HEADER.size}, {MAX_PACKET_LEN}]")
    if len(mv) - offset < total:
        raise WireError(f"truncated frame at byte {offset}: {len(mv) - offset} of {total} bytes")
    if platform != PLATFORM_XWR6843:
        raise WireError(f"frame at byte {offset}: platform 0x{platform:X}, expected 0x{PLATFORM_XWR6843:X}")
    if ntlv > MAX_TLVS:
        raise WireError(f"frame at byte {offset}: numTLVs {ntlv} > {MAX_TLVS}")
    frame = Frame(fnum, cycles, -1, np.zeros((0, 0), np.complex64), version=version,
                  subframe_number=subframe, packet_len=total)
    # the CRC first: a corrupted frame is reported as such, not by whichever field the corruption hit
    crc_at = _crc_value_at(mv, offset, total, ntlv, fnum)
    got, want = struct.unpack_from("<I", mv, crc_at)[0], frame_crc(mv, offset, total, crc_at)
    if got != want:
        raise WireError(f"frame {fnum} at byte {offset}: CRC 0x{got:08X} does not match 0x{want:08X} "
                        f"computed over the packet")
    got_profiles = False
    for _i, ttype, pos, tlen in _tlvs(mv, offset, total, ntlv, fnum):
        payload = mv[pos:pos + tlen]
        if ttype == TLV_GATED_PROFILES:
            if tlen < PROFILES_HEADER.size:
                raise WireError(f"frame {fnum}: profiles TLV of {tlen} bytes is shorter than its header")
            b0, nb, nch, e, sat, _flags = PROFILES_HEADER.unpack_from(payload, 0)
            need = PROFILES_HEADER.size + nch * nb * 4
            if tlen != need:
                raise WireError(f"frame {fnum}: profiles TLV holds {tlen} bytes, {nch} ch x {nb} bins need {need}")
            if not BLOCK_EXPONENT_MIN <= e <= BLOCK_EXPONENT_MAX:
                raise WireError(f"frame {fnum} at byte {offset}: block exponent {e} outside "
                                f"[{BLOCK_EXPONENT_MIN}, {BLOCK_EXPONENT_MAX}] (the encoder's range)")
            q = np.frombuffer(payload[PROFILES_HEADER.size:], "<i2").reshape(nch, nb, 2).astype(np.float32)
            frame.profiles = ((q[..., 0] + 1j * q[..., 1]) * np.float32(2.0 ** e)).astype(np.complex64)
            frame.first_bin, frame.block_exponent, frame.saturation_mask = b0, e, sat
            got_profiles = True
        elif ttype == TLV_TIMING:
            if tlen < TIMING_HEADER.size:
                raise WireError(f"frame {fnum}: timing TLV of {tlen} bytes is shorter than its header")
            ticks, rate, nchirp, _res = TIMING_HEADER.unpack_from(payload, 0)
            if tlen != TIMING_HEADER.size + 4 * nchirp:
                raise WireError(f"frame {fnum}: timing TLV holds {tlen} bytes for {nchirp} chirp offsets")
            frame.frame_start_ticks, frame.tick_rate_hz = ticks, rate
            frame.chirp_offsets_ticks = struct.unpack_from(f"<{nchirp}I", payload, TIMING_HEADER.size)
        elif ttype != TLV_CRC:
            frame.unknown_tlvs.append((ttype, bytes(payload)))
    if not got_profiles:
        raise WireError(f"frame {fnum} at byte {offset}: no gated-profiles TLV ({TLV_GATED_PROFILES})")
    return frame
