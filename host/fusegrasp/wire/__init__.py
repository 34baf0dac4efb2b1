"""Radar data-port wire format: TI demo header + project TLVs (docs/wire-format.md)."""
from .format import (ALIGN, FIRMWARE_VERSION, MAGIC, PLATFORM_XWR6843, TLV_GATED_PROFILES, TLV_TIMING, Frame,
                     WireError, block_exponent, decode_frame, decode_frames, encode_frame, quantise_profiles)
from .stream import DecoderStats, FrameDecoder

__all__ = ["ALIGN", "FIRMWARE_VERSION", "MAGIC", "PLATFORM_XWR6843", "TLV_GATED_PROFILES", "TLV_TIMING", "Frame",
           "WireError", "block_exponent", "decode_frame", "decode_frames", "encode_frame", "quantise_profiles",
           "DecoderStats", "FrameDecoder"]
