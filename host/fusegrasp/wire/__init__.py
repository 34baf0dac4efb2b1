"""Radar data-port wire format: TI demo header + project TLVs (docs/wire-format.md)."""
from .format import (ALIGN, BLOCK_EXPONENT_MAX, BLOCK_EXPONENT_MIN, CRC_BYTES, FIRMWARE_VERSION, MAGIC,
                     PLATFORM_XWR6843, TLV_CRC, TLV_GATED_PROFILES, TLV_TIMING, Frame, WireError, block_exponent,
                     decode_frame, encode_frame, frame_crc, quantise_profiles, seal_frame)
from .stream import DecoderStats, FrameDecoder, decode_frames

__all__ = ["ALIGN", "BLOCK_EXPONENT_MAX", "BLOCK_EXPONENT_MIN", "CRC_BYTES", "FIRMWARE_VERSION", "MAGIC",
           "PLATFORM_XWR6843", "TLV_CRC", "TLV_GATED_PROFILES", "TLV_TIMING", "Frame", "WireError", "block_exponent",
           "decode_frame", "decode_frames", "encode_frame", "frame_crc", "quantise_profiles", "seal_frame",
           "DecoderStats", "FrameDecoder"]
