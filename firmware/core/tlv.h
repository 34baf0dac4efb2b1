/* Data-port frames (docs/wire-format.md): TI out-of-box demo header, TLV 2001 (gated profiles, int16
 * with a per-frame block exponent), TLV 2002 (timing), TLV 2003 (CRC-32 of the rest of the packet),
 * zero padding to a multiple of 32 bytes.
 * tlv_pack_frame reproduces fusegrasp.wire.encode_frame byte for byte (same quantisation rule);
 * tlv_unpack_frame is the C decoder (bounds-checked, no allocation), used by tests and fuzzed. */
#ifndef TLV_H
#define TLV_H

#include "fg_types.h"

#define TLV_MAGIC_BYTES 8u
#define TLV_HEADER_BYTES 40u
#define TLV_TL_BYTES 8u
#define TLV_PROFILES_FIXED_BYTES 8u
#define TLV_TIMING_FIXED_BYTES 16u
#define TLV_ALIGN 32u
#define TLV_TYPE_GATED_PROFILES 2001u
#define TLV_TYPE_TIMING 2002u
#define TLV_TYPE_CRC 2003u
#define TLV_CRC_BYTES 4u
#define TLV_PLATFORM_XWR6843 0x000A6843u
#define TLV_MAX_PACKET_BYTES 65536u
#define TLV_MAX_TLVS 32u
/* Block exponent range: the i8 floor, and the largest e for which every int16 value times 2^e is a finite
 * float (32768 * 2^112 = 2^127). The packer clamps to it, the decoder refuses anything outside it. */
#define TLV_BLOCK_EXPONENT_MIN (-128)
#define TLV_BLOCK_EXPONENT_MAX 112

/** Exact size of a packed frame (padding included). */
#define TLV_FRAME_BYTES(channels, bins, chirps)                                                   \
    ((((size_t)TLV_HEADER_BYTES + TLV_TL_BYTES + TLV_PROFILES_FIXED_BYTES                         \
       + 4u * (size_t)(channels) * (size_t)(bins) + TLV_TL_BYTES + TLV_TIMING_FIXED_BYTES          \
       + 4u * (size_t)(chirps) + TLV_TL_BYTES + TLV_CRC_BYTES) + TLV_ALIGN - 1u) / TLV_ALIGN * TLV_ALIGN)

extern const uint8_t tlv_magic[TLV_MAGIC_BYTES];

typedef struct {
    uint32_t version;               /**< header version word (FG_FIRMWARE_VERSION) */
    uint32_t frame_number;
    uint64_t frame_start_ticks;
    uint32_t tick_rate_hz;
    uint32_t num_chirps;
    const uint32_t *chirp_offsets;  /**< [num_chirps] ticks after frame start */
    uint32_t first_bin;
    uint32_t num_bins;
    uint32_t num_channels;
    uint32_t saturation_mask;
    uint32_t subframe_number;
    const fg_cf32 *profiles;        /**< [num_channels][num_bins] */
} tlv_frame_info;

/** Block exponent: the smallest e with max |re|,|im| * 2^-e <= 32767 (0 when all zero), clamped to
 *  [TLV_BLOCK_EXPONENT_MIN, TLV_BLOCK_EXPONENT_MAX] (a block above 32767 * 2^112 saturates). Exact for float inputs; equals fusegrasp.wire.block_exponent. */
int tlv_block_exponent(const fg_cf32 *v, size_t count);

/** CRC-32 as zlib's crc32(): reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF. Pass 0
 *  to start and the previous result to continue: tlv_crc32(tlv_crc32(0, a), b) is the CRC of a then b. */
uint32_t tlv_crc32(uint32_t crc, const uint8_t *p, size_t n);

/** CRC of the frame buf[0..total) for its CRC TLV whose 4-byte value starts at buf[value_at]: every byte
 *  of the packet except those 4 (docs/wire-format.md). */
uint32_t tlv_frame_crc(const uint8_t *buf, size_t total, size_t value_at);

/** Pack one frame into out[cap]; *written = TLV_FRAME_BYTES(...). */
fg_status tlv_pack_frame(const tlv_frame_info *info, uint8_t *out, size_t cap, size_t *written);

/** A decoded frame, pointing into the caller's buffer (little-endian fields already converted). */
typedef struct {
    uint32_t version, total_len, platform, frame_number, time_cpu_cycles, num_detected, num_tlvs, subframe;
    int has_profiles, has_timing;
    uint32_t first_bin, num_bins, num_channels, saturation_mask, flags;
    int block_exponent;
    const uint8_t *iq;              /**< num_channels*num_bins*(int16 re, int16 im), little-endian */
    uint64_t frame_start_ticks;
    uint32_t tick_rate_hz, num_chirps;
    const uint8_t *chirp_offsets;   /**< num_chirps little-endian u32 */
    uint32_t unknown_tlvs;
} tlv_frame_view;

/** Decode the frame at buf[0..len): FG_OK, or FG_ERR_FORMAT (a check failed, the CRC TLV is missing or
 *  does not match, the block exponent is outside the packer's range) / FG_ERR_SIZE (the buffer ends before the frame does). The checks are those of
 *  fusegrasp.wire.decode_frame: a frame is accepted only with exactly one CRC TLV, and a matching CRC. */
fg_status tlv_unpack_frame(const uint8_t *buf, size_t len, tlv_frame_view *out);

/** Complex value i of a decoded profiles TLV (channel-major), scaled by 2^e. */
fg_cf32 tlv_view_value(const tlv_frame_view *v, uint32_t channel, uint32_t bin);

/** Streaming decoder over a caller buffer: resynchronises on the magic word like
 *  fusegrasp.wire.FrameDecoder and counts what it drops. */
typedef struct {
    uint8_t *buf;
    size_t cap, len;
    size_t pending;                 /**< bytes of the frame returned last (dropped on the next call) */
    uint32_t frames, corrupt;
    uint64_t dropped_bytes;
} tlv_stream;

void tlv_stream_init(tlv_stream *s, uint8_t *mem, size_t cap);
/** Append bytes (at most the free room; returns how many were taken). */
size_t tlv_stream_feed(tlv_stream *s, const uint8_t *data, size_t n);
/** Next complete frame: 1 and *view (valid until the next call of tlv_stream_next or tlv_stream_feed),
 *  0 when more bytes are needed. */
int tlv_stream_next(tlv_stream *s, tlv_frame_view *view);

#endif /* TLV_H */
